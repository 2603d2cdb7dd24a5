/* Arm MPS2 with the AN386 FPGA image (Cortex-M4F), as QEMU's mps2-an386 models it:
   ZBT SSRAM1 holds the code and is what the vector table boots from; ZBT SSRAM2&3 is data RAM.
   Both are 4 MiB; reports/firmware.md checks the much smaller budgets of an STM32F4-class part. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}

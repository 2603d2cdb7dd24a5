//! Device support for the Arm MPS2 board with the AN386 image (Cortex-M4F), as QEMU's
//! `mps2-an386` models it: the interrupt numbers and the vector table that `cortex-m-rt`
//! (feature `device`) and RTIC (`#[rtic::app(device = ...)]`) need, which a vendor's PAC crate
//! provides for a real part. Names and numbers follow Arm's AN386 (UARTs at 0, 2, 4, 18, 20
//! with TX one above RX; timers at 8, 9; the dual timer at 10).

/// Priority bits the NVIC implements (Arm's CMSDK Cortex-M4 has 3: eight levels).
pub const NVIC_PRIO_BITS: u8 = 3;

/// The board's interrupts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u16)]
#[allow(missing_docs)]
pub enum Interrupt {
    /// IRQ 0.
    UART0RX = 0,
    /// IRQ 1.
    UART0TX = 1,
    /// IRQ 2.
    UART1RX = 2,
    /// IRQ 3.
    UART1TX = 3,
    /// IRQ 4.
    UART2RX = 4,
    /// IRQ 5.
    UART2TX = 5,
    /// IRQ 6.
    GPIO0 = 6,
    /// IRQ 7.
    GPIO1 = 7,
    /// IRQ 8.
    TIMER0 = 8,
    /// IRQ 9.
    TIMER1 = 9,
    /// IRQ 10.
    DUALTIMER = 10,
    /// IRQ 11.
    SPI0 = 11,
    /// IRQ 12.
    UARTOVF = 12,
    /// IRQ 13.
    ETHERNET = 13,
    /// IRQ 14.
    I2S = 14,
    /// IRQ 15.
    TOUCHSCREEN = 15,
    /// IRQ 16.
    GPIO2 = 16,
    /// IRQ 17.
    GPIO3 = 17,
    /// IRQ 18.
    UART3RX = 18,
    /// IRQ 19.
    UART3TX = 19,
    /// IRQ 20.
    UART4RX = 20,
    /// IRQ 21.
    UART4TX = 21,
    /// IRQ 22.
    SPI1 = 22,
    /// IRQ 23.
    SPI2 = 23,
    /// IRQ 24.
    GPIO0_0 = 24,
    /// IRQ 25.
    GPIO0_1 = 25,
    /// IRQ 26.
    GPIO0_2 = 26,
    /// IRQ 27.
    GPIO0_3 = 27,
    /// IRQ 28.
    GPIO0_4 = 28,
    /// IRQ 29.
    GPIO0_5 = 29,
    /// IRQ 30.
    GPIO0_6 = 30,
    /// IRQ 31.
    GPIO0_7 = 31,
}

/// The name RTIC's generated code refers to the interrupts by (as in an svd2rust PAC).
pub use Interrupt as interrupt;

// SAFETY: every variant is a valid IRQ number of the board (0..32).
unsafe impl cortex_m::interrupt::InterruptNumber for Interrupt {
    #[inline]
    fn number(self) -> u16 {
        self as u16
    }
}

extern "C" {
    fn UART0RX();
    fn UART0TX();
    fn UART1RX();
    fn UART1TX();
    fn UART2RX();
    fn UART2TX();
    fn GPIO0();
    fn GPIO1();
    fn TIMER0();
    fn TIMER1();
    fn DUALTIMER();
    fn SPI0();
    fn UARTOVF();
    fn ETHERNET();
    fn I2S();
    fn TOUCHSCREEN();
    fn GPIO2();
    fn GPIO3();
    fn UART3RX();
    fn UART3TX();
    fn UART4RX();
    fn UART4TX();
    fn SPI1();
    fn SPI2();
    fn GPIO0_0();
    fn GPIO0_1();
    fn GPIO0_2();
    fn GPIO0_3();
    fn GPIO0_4();
    fn GPIO0_5();
    fn GPIO0_6();
    fn GPIO0_7();
}

/// An entry of the interrupt vector table.
#[doc(hidden)]
pub union Vector {
    handler: unsafe extern "C" fn(),
    _reserved: u32,
}

/// The interrupt part of the vector table, after cortex-m-rt's exceptions (`device.x` points
/// every name not defined by the firmware at `DefaultHandler`).
#[doc(hidden)]
#[link_section = ".vector_table.interrupts"]
#[no_mangle]
pub static __INTERRUPTS: [Vector; 32] = [
    Vector { handler: UART0RX },
    Vector { handler: UART0TX },
    Vector { handler: UART1RX },
    Vector { handler: UART1TX },
    Vector { handler: UART2RX },
    Vector { handler: UART2TX },
    Vector { handler: GPIO0 },
    Vector { handler: GPIO1 },
    Vector { handler: TIMER0 },
    Vector { handler: TIMER1 },
    Vector { handler: DUALTIMER },
    Vector { handler: SPI0 },
    Vector { handler: UARTOVF },
    Vector { handler: ETHERNET },
    Vector { handler: I2S },
    Vector {
        handler: TOUCHSCREEN,
    },
    Vector { handler: GPIO2 },
    Vector { handler: GPIO3 },
    Vector { handler: UART3RX },
    Vector { handler: UART3TX },
    Vector { handler: UART4RX },
    Vector { handler: UART4TX },
    Vector { handler: SPI1 },
    Vector { handler: SPI2 },
    Vector { handler: GPIO0_0 },
    Vector { handler: GPIO0_1 },
    Vector { handler: GPIO0_2 },
    Vector { handler: GPIO0_3 },
    Vector { handler: GPIO0_4 },
    Vector { handler: GPIO0_5 },
    Vector { handler: GPIO0_6 },
    Vector { handler: GPIO0_7 },
];

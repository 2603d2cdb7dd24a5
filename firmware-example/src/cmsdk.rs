//! Drivers for the two Arm CMSDK peripherals the control loop uses, as the MPS2 AN386 board
//! (and QEMU's `mps2-an386`) maps them: the APB UART (UART0 at `0x4000_4000`) and the APB
//! timers (TIMER0 at `0x4000_0000`, TIMER1 at `0x4000_1000`), both clocked at 25 MHz. On
//! another part these are the pieces to replace (its PAC or HAL has the same operations).

use core::ptr::{read_volatile, write_volatile};

/// The board's peripheral clock, Hz.
pub const PCLK_HZ: u32 = 25_000_000;

/// A CMSDK APB UART.
pub struct Uart {
    base: usize,
}

const UART_DATA: usize = 0x00;
const UART_STATE: usize = 0x04;
const UART_CTRL: usize = 0x08;
const UART_BAUDDIV: usize = 0x10;
const STATE_TX_FULL: u32 = 1 << 0;
const STATE_RX_FULL: u32 = 1 << 1;
const CTRL_TX_EN: u32 = 1 << 0;
const CTRL_RX_EN: u32 = 1 << 1;

impl Uart {
    /// UART0 of the board.
    ///
    /// # Safety
    /// Only one `Uart` for the same peripheral may exist.
    pub unsafe fn uart0() -> Self {
        Self { base: 0x4000_4000 }
    }

    fn read(&self, offset: usize) -> u32 {
        // SAFETY: `base + offset` is a register of this peripheral, always mapped.
        unsafe { read_volatile((self.base + offset) as *const u32) }
    }

    fn write(&self, offset: usize, value: u32) {
        // SAFETY: as in `read`; writes only configure or feed this UART.
        unsafe { write_volatile((self.base + offset) as *mut u32, value) }
    }

    /// Enables transmit and receive at `baud` (no interrupts: the control task polls).
    pub fn enable(&mut self, baud: u32) {
        // The divider must be at least 16.
        self.write(UART_BAUDDIV, (PCLK_HZ / baud.max(1)).max(16));
        self.write(UART_CTRL, CTRL_TX_EN | CTRL_RX_EN);
    }

    /// The next received byte, if one is there.
    pub fn try_read(&mut self) -> Option<u8> {
        if self.read(UART_STATE) & STATE_RX_FULL != 0 {
            Some(self.read(UART_DATA) as u8)
        } else {
            None
        }
    }

    /// Sends `bytes`, waiting while the transmit buffer is full.
    pub fn write_all(&mut self, bytes: &[u8]) {
        for b in bytes {
            while self.read(UART_STATE) & STATE_TX_FULL != 0 {}
            self.write(UART_DATA, u32::from(*b));
        }
    }
}

/// A CMSDK APB timer: a 32-bit down-counter at [`PCLK_HZ`] that reloads and interrupts at 0.
pub struct Timer {
    base: usize,
}

const TIMER_CTRL: usize = 0x00;
const TIMER_VALUE: usize = 0x04;
const TIMER_RELOAD: usize = 0x08;
const TIMER_INTCLEAR: usize = 0x0C;
const TIMER_EN: u32 = 1 << 0;
const TIMER_IRQ_EN: u32 = 1 << 3;

impl Timer {
    /// TIMER0 (IRQ 8).
    ///
    /// # Safety
    /// Only one `Timer` for the same peripheral may exist.
    pub unsafe fn timer0() -> Self {
        Self { base: 0x4000_0000 }
    }

    /// TIMER1 (IRQ 9).
    ///
    /// # Safety
    /// Only one `Timer` for the same peripheral may exist.
    pub unsafe fn timer1() -> Self {
        Self { base: 0x4000_1000 }
    }

    fn read(&self, offset: usize) -> u32 {
        // SAFETY: `base + offset` is a register of this timer, always mapped.
        unsafe { read_volatile((self.base + offset) as *const u32) }
    }

    fn write(&self, offset: usize, value: u32) {
        // SAFETY: as in `read`; writes only configure this timer.
        unsafe { write_volatile((self.base + offset) as *mut u32, value) }
    }

    /// Counts down from `reload`, reloading at 0; with `interrupt`, raises its IRQ there.
    pub fn start(&mut self, reload: u32, interrupt: bool) {
        self.write(TIMER_CTRL, 0);
        self.write(TIMER_RELOAD, reload);
        self.write(TIMER_VALUE, reload);
        self.write(TIMER_INTCLEAR, 1);
        self.write(
            TIMER_CTRL,
            TIMER_EN | if interrupt { TIMER_IRQ_EN } else { 0 },
        );
    }

    /// Stops counting, keeping the count.
    pub fn pause(&mut self) {
        let ctrl = self.read(TIMER_CTRL);
        self.write(TIMER_CTRL, ctrl & !TIMER_EN);
    }

    /// Counts on from where [`Timer::pause`] stopped.
    pub fn resume(&mut self) {
        let ctrl = self.read(TIMER_CTRL);
        self.write(TIMER_CTRL, ctrl | TIMER_EN);
    }

    /// Clears a pending interrupt of the timer.
    pub fn clear_interrupt(&mut self) {
        self.write(TIMER_INTCLEAR, 1);
    }

    /// Ticks counted since the last reload to `u32::MAX` (a free-running clock when started
    /// with that reload: it wraps after 171 s).
    pub fn elapsed(&self) -> u32 {
        u32::MAX - self.read(TIMER_VALUE)
    }
}

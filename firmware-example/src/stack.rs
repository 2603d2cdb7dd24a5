//! Peak stack use: `cortex-m-rt`'s `paint-stack` feature fills the stack region with
//! [`cortex_m_rt::STACK_PAINT_VALUE`] before `main`; the deepest word no longer holding it marks
//! the high-water mark.

use core::sync::atomic::{AtomicUsize, Ordering};

extern "C" {
    /// Lowest address of the stack region (end of statics), from cortex-m-rt's `link.x`.
    static _stack_end: u32;
    /// Initial stack pointer (top of RAM), from cortex-m-rt's `link.x`.
    static _stack_start: u32;
}

/// Deepest use seen before the last [`repaint`].
static EARLIER_PEAK: AtomicUsize = AtomicUsize::new(0);

/// Bytes of stack used since start-up: the deepest overwritten word, or an earlier peak
/// recorded by [`repaint`] if that was deeper.
pub fn peak_bytes() -> usize {
    phase_peak_bytes().max(EARLIER_PEAK.load(Ordering::Relaxed))
}

/// Bytes of stack used since the last [`repaint`] (or start-up).
pub fn phase_peak_bytes() -> usize {
    let (bottom, top) = bounds();
    let mut address = bottom;
    while address < top {
        // SAFETY: `address` is word aligned and inside the RAM region between the statics and
        // the initial stack pointer, which is always mapped.
        let word = unsafe { core::ptr::read_volatile(address as *const u32) };
        if word != cortex_m_rt::STACK_PAINT_VALUE {
            break;
        }
        address += 4;
    }
    top - address
}

/// Bytes between the end of the statics and the top of RAM.
pub fn region_bytes() -> usize {
    let (bottom, top) = bounds();
    top - bottom
}

/// `(lowest, highest)` address of the stack region; taking a static's address is safe.
fn bounds() -> (usize, usize) {
    (
        core::ptr::addr_of!(_stack_end) as usize,
        core::ptr::addr_of!(_stack_start) as usize,
    )
}

/// Paints the free part of the stack again (everything more than `GUARD` bytes below the
/// current stack pointer), so that the next [`peak_bytes`] measures only what runs after.
pub fn repaint() {
    /// Room left below the stack pointer for this function's callees and an exception frame.
    const GUARD: usize = 512;
    EARLIER_PEAK.fetch_max(phase_peak_bytes(), Ordering::Relaxed);
    let (bottom, _) = bounds();
    let sp = cortex_m::register::msp::read() as usize;
    let mut address = bottom;
    while address + GUARD < sp {
        // SAFETY: the words between the end of the statics and `GUARD` bytes below the stack
        // pointer are unused stack.
        unsafe { core::ptr::write_volatile(address as *mut u32, cortex_m_rt::STACK_PAINT_VALUE) };
        address += 4;
    }
}

//! Peak stack use: `cortex-m-rt`'s `paint-stack` feature fills the stack region with
//! [`cortex_m_rt::STACK_PAINT_VALUE`] before `main`; the deepest word no longer holding it marks
//! the high-water mark.

extern "C" {
    /// Lowest address of the stack region (end of statics), from cortex-m-rt's `link.x`.
    static _stack_end: u32;
    /// Initial stack pointer (top of RAM), from cortex-m-rt's `link.x`.
    static _stack_start: u32;
}

/// Bytes of stack used so far, from the top of the stack to the deepest overwritten word.
pub fn peak_bytes() -> usize {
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

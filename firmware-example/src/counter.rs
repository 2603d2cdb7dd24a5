//! A 64-bit tick counter on SysTick (core clock, 24-bit, extended by counting wraps in its
//! exception) and its conversion to instructions.
//!
//! Under QEMU with `-icount shift=0`, virtual time advances 1 ns per executed instruction and
//! SysTick ticks at the 25 MHz system clock of the MPS2 board model, so one tick is 40
//! instructions. [`calibrate`] measures that ratio on a loop of known length instead of
//! assuming it, and fails if the counter does not follow the instruction count. On a real board
//! the ticks are core clock cycles and are reported as such.

use core::arch::asm;
use core::sync::atomic::{AtomicU32, Ordering};
use cortex_m::peripheral::{syst::SystClkSource, SCB, SYST};
use cortex_m_rt::exception;

/// SysTick counts down from this value; a period is `RELOAD + 1` = 2^24 ticks.
const RELOAD: u32 = 0x00FF_FFFF;
const PERIOD_BITS: u32 = 24;

/// Completed SysTick periods, incremented by the SysTick exception.
static WRAPS: AtomicU32 = AtomicU32::new(0);

#[exception]
fn SysTick() {
    WRAPS.fetch_add(1, Ordering::Relaxed);
}

/// Free-running tick counter (owns SysTick).
pub struct TickCounter {
    _syst: SYST,
}

impl TickCounter {
    /// Starts SysTick on the core clock with its wrap interrupt enabled.
    pub fn start(mut syst: SYST) -> Self {
        syst.disable_counter();
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(RELOAD);
        syst.clear_current();
        syst.enable_interrupt();
        syst.enable_counter();
        // The cleared counter reads 0 until its first reload; wait for that so time starts
        // at the top of a period (a reload takes one tick).
        for _ in 0..1_000 {
            if SYST::get_current() != 0 {
                break;
            }
        }
        Self { _syst: syst }
    }

    /// Ticks since [`TickCounter::start`].
    #[inline(never)]
    pub fn now(&self) -> u64 {
        // A wrap between the two loads of WRAPS changes it: read again (at most a few times,
        // as a wrap takes 2^24 ticks). A wrap whose exception is still pending shows as a
        // pending SysTick with the counter just reloaded.
        let mut wraps = WRAPS.load(Ordering::Acquire);
        let mut current = SYST::get_current();
        for _ in 0..4 {
            let pending = SCB::is_pendst_pending();
            let again = WRAPS.load(Ordering::Acquire);
            if again == wraps {
                if pending && current > RELOAD / 2 {
                    wraps = wraps.wrapping_add(1);
                }
                break;
            }
            wraps = again;
            current = SYST::get_current();
        }
        (u64::from(wraps) << PERIOD_BITS) | u64::from(RELOAD - current)
    }
}

/// Instructions one tick of rounding can hide under QEMU (the MPS2's 25 MHz clock at 1 GHz
/// of virtual instruction rate).
pub const TICK_SLACK: u64 = 40;

/// The unit counts are reported in.
#[cfg(feature = "qemu")]
pub const UNIT: &str = "instructions";
/// The unit counts are reported in.
#[cfg(not(feature = "qemu"))]
pub const UNIT: &str = "cycles";

/// Result of [`calibrate`].
#[derive(Clone, Copy)]
pub struct Calibration {
    /// Instructions per tick under QEMU (1 on a board, where ticks are cycles).
    pub units_per_tick: u64,
    /// Ticks the reference loop took.
    pub reference_ticks: u64,
    /// Instructions the reference loop executes.
    pub reference_instructions: u64,
    /// Whether the ticks matched the known instruction count to within one tick.
    pub consistent: bool,
}

impl Calibration {
    /// Converts a tick interval to the report's unit.
    pub fn units(&self, ticks: u64) -> u64 {
        ticks.saturating_mul(self.units_per_tick)
    }
}

/// Executes exactly `2 * iterations` instructions (`subs` + `bne` per iteration), `iterations >= 1`.
#[inline(always)]
pub fn spin(iterations: u32) {
    // SAFETY: register-only loop, no memory or stack access.
    unsafe {
        asm!(
            "2:",
            "subs {n}, {n}, #1",
            "bne 2b",
            n = inout(reg) iterations.max(1) => _,
            options(nomem, nostack),
        );
    }
}

/// Ticks of `spin(iterations)` including the counter reads around it.
fn time_spin(counter: &TickCounter, iterations: u32) -> u64 {
    let start = counter.now();
    spin(iterations);
    counter.now().wrapping_sub(start)
}

/// Times two loops of known length; their difference cancels the counter-read overhead.
pub fn calibrate(counter: &TickCounter) -> Calibration {
    const SHORT: u32 = 100_000;
    const LONG: u32 = 1_100_000;
    let reference_instructions = 2 * u64::from(LONG - SHORT);
    let reference_ticks = time_spin(counter, LONG).saturating_sub(time_spin(counter, SHORT));
    if cfg!(not(feature = "qemu")) {
        return Calibration {
            units_per_tick: 1,
            reference_ticks,
            reference_instructions,
            consistent: reference_ticks > 0,
        };
    }
    let units_per_tick = (reference_instructions + reference_ticks / 2)
        .checked_div(reference_ticks)
        .unwrap_or(0);
    let measured = reference_ticks * units_per_tick;
    let consistent =
        units_per_tick > 0 && measured.abs_diff(reference_instructions) <= units_per_tick;
    Calibration {
        units_per_tick,
        reference_ticks,
        reference_instructions,
        consistent,
    }
}

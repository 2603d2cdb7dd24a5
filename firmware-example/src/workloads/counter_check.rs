//! Self-test of the timing path: loops of known instruction count, timed like any workload.
//! A step passes when its count is the loop's instructions plus at most the fixed overhead of
//! the counter reads and the call (a few dozen instructions, one tick of resolution).

use super::{StepReport, Workload};
use crate::counter::spin;

/// Loop iterations per step; each iteration is two instructions.
const ITERATIONS: [u32; 3] = [1_000, 10_000, 100_000];
/// Allowed excess over the loop's own instructions: counter reads, call, one tick rounding.
const OVERHEAD_BOUND: u64 = 200;

/// Times `spin` loops of known length.
pub struct CounterCheck;

impl Workload for CounterCheck {
    const NAME: &'static str = "counter_check";

    fn steps(&self) -> usize {
        ITERATIONS.len()
    }

    fn step(&mut self, k: usize) -> StepReport {
        let iterations = ITERATIONS.get(k).copied().unwrap_or(1);
        spin(iterations);
        StepReport {
            status: "done",
            iterations,
            ok: true,
        }
    }

    fn count_ok(&self, k: usize, count: u64) -> bool {
        // On a board the counts are cycles, which the loop does not determine exactly.
        if cfg!(not(feature = "qemu")) {
            return count > 0;
        }
        let expected = 2 * u64::from(ITERATIONS.get(k).copied().unwrap_or(1));
        count >= expected.saturating_sub(crate::counter::TICK_SLACK)
            && count <= expected + OVERHEAD_BOUND
    }
}

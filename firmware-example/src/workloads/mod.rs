//! The timed workloads and the loop that runs, times and reports them.
//!
//! Each workload owns its buffers in a `static` (no heap); [`run`] times every step with the
//! tick counter and prints one `HMPC step` line per step and an `HMPC summary` line.

use crate::counter::{Calibration, TickCounter, UNIT};
use crate::real::Real;
use crate::report::out;
use core::sync::atomic::{compiler_fence, Ordering};

pub mod counter_check;
pub mod model;
#[cfg(feature = "mpc")]
pub mod mpc;
pub mod wbc;

/// What one step of a workload reports.
#[derive(Clone, Copy)]
pub struct StepReport {
    /// Solver or algorithm status, e.g. `"solved"`.
    pub status: &'static str,
    /// Iterations the step took (0 where the workload has none).
    pub iterations: u32,
    /// Whether the status counts as a success.
    pub ok: bool,
}

impl StepReport {
    /// A failed step with `status`.
    pub fn failed(status: &'static str) -> Self {
        Self {
            status,
            iterations: 0,
            ok: false,
        }
    }
}

/// A part of a step the workload timed itself (e.g. the solver inside an MPC step).
#[derive(Clone, Copy)]
pub struct SubCount {
    /// Ticks the part took.
    pub ticks: u64,
    /// Its status.
    pub status: &'static str,
    /// Its iterations.
    pub iterations: u32,
    /// Whether the status counts as a success.
    pub ok: bool,
}

/// A repeatable piece of work, timed step by step.
pub trait Workload {
    /// Name in the report (`workload=` field).
    const NAME: &'static str;
    /// Name of the part [`Workload::sub_count`] reports, if any.
    const SUB_NAME: &'static str = "";
    /// Number of steps to run.
    fn steps(&self) -> usize;
    /// Sets up step `k` (loads its state); not timed. `false` fails the step.
    fn prepare(&mut self, _k: usize) -> bool {
        true
    }
    /// Runs step `k`: the timed part.
    fn step(&mut self, k: usize) -> StepReport;
    /// Values step `k` produced that the report compares with the host (e.g. torques);
    /// read after the timer stopped.
    fn outputs(&self) -> &[Real] {
        &[]
    }
    /// The part of the last step the workload timed itself, if it did.
    fn sub_count(&self) -> Option<SubCount> {
        None
    }
    /// Whether step `k`'s count is plausible; only workloads of known cost override this.
    fn count_ok(&self, _k: usize, _count: u64) -> bool {
        true
    }
}

/// The most steps one workload records for its median: the paper run's samples, the longest
/// workload. The counts are on the stack under every step, so they are no larger than that (a
/// 256-entry buffer added 1 KB to the report's peak stack per `run` on the call chain).
pub const MAX_STEPS: usize = hmpc_core::mpc::scorpio::SAMPLES;

/// Runs every step of `workload`, printing each and a summary (median, max); returns the
/// number of failed steps. Not inlined: the caller's frame would hold the counts of every
/// workload it runs, under each of their steps.
#[inline(never)]
pub fn run<W: Workload>(
    workload: &mut W,
    counter: &TickCounter,
    calibration: &Calibration,
) -> usize {
    crate::stack::repaint();
    let mut counts = [0u32; MAX_STEPS];
    let steps = workload.steps();
    if steps > MAX_STEPS {
        out!(
            "HMPC summary workload={} steps={} failed={} error=more_steps_than_recorded",
            W::NAME,
            steps,
            steps
        );
        return steps;
    }
    let mut failed = 0;
    for (k, count) in counts.iter_mut().enumerate().take(steps) {
        let prepared = workload.prepare(k);
        compiler_fence(Ordering::SeqCst);
        let start = counter.now();
        compiler_fence(Ordering::SeqCst);
        let report = workload.step(k);
        compiler_fence(Ordering::SeqCst);
        let ticks = counter.now().wrapping_sub(start);
        compiler_fence(Ordering::SeqCst);
        *count = u32::try_from(calibration.units(ticks)).unwrap_or(u32::MAX);
        let report = StepReport {
            ok: prepared && report.ok && workload.count_ok(k, u64::from(*count)),
            ..report
        };
        if !report.ok {
            failed += 1;
        }
        out!(
            "HMPC step workload={} k={} status={} ok={} iterations={} count={} unit={}",
            W::NAME,
            k,
            report.status,
            report.ok as u32,
            report.iterations,
            *count,
            UNIT
        );
        if let Some(sub) = workload.sub_count() {
            if !sub.ok {
                failed += 1;
            }
            out!(
                "HMPC step workload={} k={} status={} ok={} iterations={} count={} unit={}",
                W::SUB_NAME,
                k,
                sub.status,
                sub.ok as u32,
                sub.iterations,
                calibration.units(sub.ticks),
                UNIT
            );
        }
        for (j, value) in workload.outputs().iter().enumerate() {
            out!(
                "HMPC output workload={} k={} j={} value={}",
                W::NAME,
                k,
                j,
                *value
            );
        }
    }
    let recorded = &mut counts[..steps];
    insertion_sort(recorded);
    let median = match steps {
        0 => 0,
        n if n % 2 == 1 => recorded[n / 2],
        n => ((u64::from(recorded[n / 2 - 1]) + u64::from(recorded[n / 2])) / 2) as u32,
    };
    let max = recorded.last().copied().unwrap_or(0);
    out!(
        "HMPC summary workload={} steps={} median={} max={} failed={} unit={} stack_bytes={}",
        W::NAME,
        steps,
        median,
        max,
        failed,
        UNIT,
        crate::stack::phase_peak_bytes()
    );
    failed
}

/// Sorts a few hundred counts in place (`core`'s sort would add some 5 KB of flash).
fn insertion_sort(values: &mut [u32]) {
    for i in 1..values.len() {
        let mut j = i;
        while j > 0 && values[j - 1] > values[j] {
            values.swap(j - 1, j);
            j -= 1;
        }
    }
}

//! The paper's §IV scenario for [`ScorpioReduced`]: wrist (x, y) ≫ elbow (x, z) with
//! `K_p = 40`, `K_v = 2`, straight-line references over `[0, 0.8]` s sampled at `Δt = 10 ms`.

use crate::real::Real;
use hmpc_core::mpc::scorpio;
use hmpc_core::task::{LinearTrajectory, TaskError, TaskSet};

/// Tasks in the hierarchy (of the paper's controller layout).
pub const TASKS: usize = scorpio::K;
/// Sample period `Δt` (s).
pub const DT: f64 = 0.01;
/// Samples over `[0, 0.8]` s.
pub const SAMPLES: usize = 80;

/// The paper's task hierarchy (the definition in `hmpc_core::mpc::scorpio`).
pub fn tasks() -> Result<TaskSet<Real, TASKS>, TaskError> {
    scorpio::paper_tasks::<Real>()
}

/// The paper's references: straight lines from the initial task positions, held afterwards.
pub fn trajectory() -> LinearTrajectory<Real, TASKS> {
    scorpio::paper_trajectory::<Real>()
}

//! The paper's §IV scenario for [`ScorpioReduced`]: wrist (x, y) ≫ elbow (x, z) with
//! `K_p = 40`, `K_v = 2`, straight-line references over `[0, 0.8]` s sampled at `Δt = 10 ms`.

use crate::real::Real;
use hmpc_core::models::ScorpioReduced;
use hmpc_core::scalar::Scalar;
use hmpc_core::task::{Axis, LinearTrajectory, Task, TaskError, TaskSet};
use nalgebra::SVector;

/// Tasks in the hierarchy.
pub const TASKS: usize = 2;
/// Sample period `Δt` (s).
pub const DT: f64 = 0.01;
/// Samples over `[0, 0.8]` s.
pub const SAMPLES: usize = 80;

/// The paper's task hierarchy.
pub fn tasks() -> Result<TaskSet<Real, TASKS>, TaskError> {
    let kp = [Real::from_f64(40.0); 2];
    let kv = [Real::from_f64(2.0); 2];
    let mut set = TaskSet::new();
    set.push(Task::new(
        "wrist",
        ScorpioReduced::WRIST,
        &[Axis::X, Axis::Y],
        &kp,
        &kv,
    )?)?;
    set.push(Task::new(
        "elbow",
        ScorpioReduced::ELBOW,
        &[Axis::X, Axis::Z],
        &kp,
        &kv,
    )?)?;
    Ok(set)
}

/// The paper's references: straight lines from the initial task positions, held afterwards.
pub fn trajectory() -> LinearTrajectory<Real, TASKS> {
    let point = |a: f64, b: f64| SVector::<Real, 3>::new(Real::from_f64(a), Real::from_f64(b), 0.0);
    LinearTrajectory {
        start: [point(0.0531, -0.4634), point(0.0780, -0.3622)],
        end: [point(-0.0469, -0.5634), point(0.1780, -0.1597)],
        t0: 0.0,
        tf: 0.8,
    }
}

/// The paper's initial configuration (loops closed), at rest.
pub fn initial_state() -> (SVector<Real, 8>, SVector<Real, 8>) {
    (
        SVector::from_fn(|j, _| Real::from_f64(ScorpioReduced::PAPER_INITIAL[j])),
        SVector::zeros(),
    )
}

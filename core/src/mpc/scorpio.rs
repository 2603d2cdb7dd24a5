//! The MPC for Scorpio with a rigid wrist ([`ScorpioReduced`], the paper's §IV): its types
//! (declared with [`crate::mpc_types!`], which derives every size) and the paper's settings.
//!
//! The default form eliminates the constraint force through the linearised loop closure
//! (`NV = NA = 4` per stage, no equalities): the same QCQP as the paper's `u = [Γ; F_c]` with
//! `4 N_p` equalities, at half the variables (see `docs/paper-notes.md`). The `*Force*` aliases
//! keep `F_c` as variables.
//!
//! ```
//! use hmpc_core::mpc::scorpio::{self, ScorpioMpc10, ScorpioSolver10};
//! let mpc: Box<ScorpioMpc10<f64>> = Box::new(ScorpioMpc10::new(
//!     scorpio::paper_settings(),
//!     scorpio::paper_tasks().unwrap(),
//! ));
//! let solver = ScorpioSolver10::<f64>::new(Default::default());
//! # let _ = (mpc, solver);
//! ```

use super::condense::{CondenseSettings, HierarchyMode};
use super::controller::MpcSettings;
use crate::linearise::{CostForm, LinearisationSettings, TaskWeight};
use crate::models::ScorpioReduced;
use crate::qcqp::{is_double_precision, Settings};
use crate::real::{lit, Real};
use crate::safety::SafetySettings;
use crate::task::{Axis, LinearTrajectory, Task, TaskError, TaskSet};
use crate::wbc::WbcSettings;
use nalgebra::SVector;

crate::mpc_types! {
    /// The paper's controller: `N_p = 10`, wrist (x, y) ≫ elbow (x, z), `F_c` eliminated.
    pub mod np10 {
        robot: ScorpioReduced,
        horizon: 10,
        task_rows: [2, 2],
        stage: eliminated,
    }
}

crate::mpc_types! {
    /// [`np10`] with `N_p = 5`.
    pub mod np5 {
        robot: ScorpioReduced,
        horizon: 5,
        task_rows: [2, 2],
        stage: eliminated,
    }
}

crate::mpc_types! {
    /// [`np10`] with `N_p = 20`.
    pub mod np20 {
        robot: ScorpioReduced,
        horizon: 20,
        task_rows: [2, 2],
        stage: eliminated,
    }
}

crate::mpc_types! {
    /// [`np10`] with `F_c` kept as variables and the loop closure as `4 N_p` equalities.
    pub mod force10 {
        robot: ScorpioReduced,
        horizon: 10,
        task_rows: [2, 2],
        stage: force,
    }
}

pub use np10::{K, NA, NC, NQ, NRH, NT, NU, NX};

/// The paper's control period `Δt` (s).
pub const DT: f64 = 0.01;
/// The paper's number of samples `N` over `[0, 0.8]` s.
pub const SAMPLES: usize = 80;
/// The paper's execution horizon `N_e`.
pub const EXECUTION_STEPS: usize = 3;
/// The re-plan's budget of interior-point iterations. On the Cortex-M4F an iteration of the
/// paper's QCQP costs about 0.55 M instructions after ≈ 0.5 M of set-up
/// (`reports/firmware-interior-point.md`), so the budget bounds a re-plan's solve at ≈ 9 M
/// instructions, ≈ 72 ms at 125 M instructions/s.
pub const REPLAN_ITERATIONS: usize = 15;

/// The paper's horizon `N_p = 10` ([`np10`]).
pub type ScorpioMpc10<T> = np10::Mpc<T>;
/// `N_p = 5` ([`np5`]).
pub type ScorpioMpc5<T> = np5::Mpc<T>;
/// `N_p = 20` ([`np20`]).
pub type ScorpioMpc20<T> = np20::Mpc<T>;
/// `N_p = 10` with `F_c` kept as variables ([`force10`]).
pub type ScorpioForceMpc10<T> = force10::Mpc<T>;

/// Solver for [`ScorpioMpc10`].
pub type ScorpioSolver10<T> = np10::Solver<T>;
/// Solver for [`ScorpioMpc5`].
pub type ScorpioSolver5<T> = np5::Solver<T>;
/// Solver for [`ScorpioMpc20`].
pub type ScorpioSolver20<T> = np20::Solver<T>;
/// Solver for [`ScorpioForceMpc10`].
pub type ScorpioForceSolver10<T> = force10::Solver<T>;

/// The model.
pub const MODEL: ScorpioReduced = ScorpioReduced;

/// The paper's tasks: wrist (x, y) ≫ elbow (x, z), `K_p = diag(40, 40)`, `K_v = diag(2, 2)`.
pub fn paper_tasks<T: Real>() -> Result<TaskSet<T, K>, TaskError> {
    let kp = [lit::<T>(40.0), lit(40.0)];
    let kv = [lit::<T>(2.0), lit(2.0)];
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

/// The paper's trajectories: straight lines over `[0, 0.8]` s, held afterwards.
pub fn paper_trajectory<T: Real>() -> LinearTrajectory<T, K> {
    let v = |a: f64, b: f64| SVector::<T, 3>::new(lit(a), lit(b), lit(0.0));
    LinearTrajectory {
        start: [v(0.0531, -0.4634), v(0.0780, -0.3622)],
        end: [v(-0.0469, -0.5634), v(0.1780, -0.1597)],
        t0: lit(0.0),
        tf: lit(0.8),
    }
}

/// The default MPC settings for the paper's scenario (documented in `docs/paper-notes.md`),
/// for a robot with `A` actuated joints (only a torque limit depends on them, and there is none):
/// they serve as the defaults of any robot's scenario.
pub fn paper_settings<T: Real, const A: usize>() -> MpcSettings<T, A> {
    MpcSettings {
        linearisation: LinearisationSettings {
            dt: lit(DT),
            baumgarte: lit(20.0),
            cost_form: CostForm::Exact,
            // Each task's weight (1, from paper_tasks): the stacked task inertia grows without
            // bound as the elbow reaches its limit (t ≈ 0.6 s), see docs/paper-notes.md.
            weight: TaskWeight::PerTask,
        },
        condense: CondenseSettings {
            input_regularisation: lit(1e-6),
            velocity_increment_weight: lit(0.0),
            terminal_weight: lit(10.0),
            hierarchy: HierarchyMode::Elastic { penalty: lit(1e2) },
            hierarchy_margin: lit(0.0),
            velocity_limit: None,
        },
        force_weight: lit(1e-6),
        execution_steps: EXECUTION_STEPS,
        torque_limit: None,
        wbc: WbcSettings::default(),
        safety: SafetySettings::default(),
    }
}

/// Solver settings for the paper's MPC, by precision (measured on the paper run, see
/// `docs/paper-notes.md`):
/// - f64: the defaults without iterative refinement (three steps by default). 0, 1 and 3 steps
///   give the same 27 plans (Clarabel agreement 7.2e-10 either way): with the static
///   regularisation at 1e-12 the one-shot residual is under the refinement target at every
///   solve of the run, so the residual evaluations (≈ 15% of a re-plan at three steps) buy
///   nothing here.
/// - f32: feasibility and gap tolerances 1e-4 instead of 1e-5. At 1e-5 the re-plan where the
///   elbow reaches its limit (sample 57) runs out of f32 digits and ends `almost_solved` (WBC
///   fallback); at 1e-4 all 27 re-plans end `solved` in at most 7 iterations.
/// - both: the active-set method first ([`Settings::active_set`]). At the solution of every
///   plan of the paper run no hierarchy constraint is active (the slack sits at 0), so one
///   factorisation of the condensed Hessian solves it; the interior point stays as the
///   fallback for a working set that does not settle in its passes.
/// - both: no active-set polish after an interior-point solve: those plans end `solved`, so
///   it would cost a factorisation or two per re-plan for digits the controller does not use.
/// - both: a budget of [`REPLAN_ITERATIONS`] interior-point iterations. A plan that has not
///   converged by then ends `max_iterations` and the step falls back to the WBC (counted in the
///   host's `solve_status_counts` and `fallback_steps`); every plan of the paper run needs at
///   most 7 (interior point alone, f32).
pub fn solver_settings<T: Real>() -> Settings<T> {
    let defaults = Settings::<T>::default()
        .with_polish(false)
        .with_active_set(true)
        .with_max_iter(REPLAN_ITERATIONS);
    if is_double_precision::<T>() {
        defaults.with_refine_steps(0)
    } else {
        defaults.with_tolerance(lit(1e-4))
    }
}

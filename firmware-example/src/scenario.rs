//! The paper's §IV scenario for [`ScorpioReduced`]: wrist (x, y) ≫ elbow (x, z) with
//! `K_p = 40`, `K_v = 2`, straight-line references over `[0, 0.8]` s sampled at `Δt = 10 ms`;
//! and the MPC of the scenario file the firmware is built for (`HMPC_SCENARIO`, default
//! `scenarios/paper.toml`): `build.rs` reads the file with the host's loader and checks that it
//! changes only the task weights and the hierarchy's mode, penalty and margin, which
//! [`mpc_settings`] and [`mpc_tasks`] put into the paper's.
//!
//! [`ScorpioReduced`]: hmpc_core::models::ScorpioReduced

use crate::real::Real;
use hmpc_core::mpc::scorpio;
use hmpc_core::task::{LinearTrajectory, TaskError, TaskSet};

#[cfg(feature = "mpc")]
pub use controller::{hierarchy_name, mpc_settings, mpc_tasks, NAME, PAPER_CONTROLLER};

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

/// The built-for scenario's MPC (read by the MPC workload only, feature `mpc`).
#[cfg(feature = "mpc")]
mod controller {
    use super::{tasks, TASKS};
    use crate::real::Real;
    use hmpc_core::mpc::condense::HierarchyMode;
    use hmpc_core::mpc::controller::MpcSettings;
    use hmpc_core::mpc::scorpio::{self, NA};
    use hmpc_core::real::lit;
    use hmpc_core::task::{TaskError, TaskSet};

    mod generated {
        use hmpc_core::mpc::condense::HierarchyMode;
        use hmpc_core::real::{lit, Real};
        include!(concat!(env!("OUT_DIR"), "/scenario.rs"));
    }

    pub use generated::{NAME, PAPER_CONTROLLER};
    /// The built-for scenario's MPC settings in [`Real`] (the paper's, exactly, for the paper's
    /// controller).
    pub fn mpc_settings() -> MpcSettings<Real, NA> {
        let mut settings = scorpio::paper_settings();
        if !PAPER_CONTROLLER {
            settings.condense.hierarchy = generated::hierarchy::<Real>();
            settings.condense.hierarchy_margin = lit(generated::HIERARCHY_MARGIN);
        }
        settings
    }

    /// The built-for scenario's tasks: the paper's with the scenario's weights.
    pub fn mpc_tasks() -> Result<TaskSet<Real, TASKS>, TaskError> {
        let paper = tasks()?;
        if PAPER_CONTROLLER {
            return Ok(paper);
        }
        let mut set = TaskSet::new();
        for (task, weight) in paper.tasks().iter().zip(generated::TASK_WEIGHTS) {
            set.push(task.with_weight(lit(weight))?)?;
        }
        Ok(set)
    }

    /// The name of the built-for scenario's hierarchy mode, for the report.
    pub fn hierarchy_name() -> &'static str {
        match generated::hierarchy::<Real>() {
            HierarchyMode::Off => "off",
            HierarchyMode::Hard => "hard",
            HierarchyMode::Elastic { .. } => "elastic",
        }
    }
}

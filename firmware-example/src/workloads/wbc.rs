//! One step of the hierarchical WBC (constrained dynamics + prioritised torques) at the states
//! of the paper scenario's nominal trajectory (the shipped table, [`crate::nominal`]).

use super::{StepReport, Workload};
use crate::real::Real;
use crate::scenario;
use hmpc_core::models::ScorpioReduced;
use hmpc_core::scalar::Scalar;
use hmpc_core::task::{LinearTrajectory, TaskReference, TaskSet, TaskTrajectory};
use hmpc_core::wbc::{Wbc, WbcError, WbcSettings};

use hmpc_core::mpc::scorpio::np10::{K, NA, NC, NQ};

/// Workspaces of the WBC workload.
pub struct WbcRun {
    tasks: Option<TaskSet<Real, K>>,
    trajectory: LinearTrajectory<Real, K>,
    settings: WbcSettings<Real>,
    stage: usize,
    references: [TaskReference<Real>; K],
    wbc: Wbc<Real, NQ, NA, NC, K>,
    torque: [Real; NA],
}

impl WbcRun {
    /// The paper's tasks and trajectory.
    pub fn new() -> Self {
        let trajectory = scenario::trajectory();
        let rest = TaskReference::at_rest(trajectory.start[0]);
        Self {
            tasks: scenario::tasks().ok(),
            trajectory,
            settings: WbcSettings::default(),
            stage: 0,
            references: [rest; K],
            wbc: Wbc::new(),
            torque: [0.0; NA],
        }
    }
}

fn error_name(error: &WbcError) -> &'static str {
    match error {
        WbcError::Constrained(_) => "constrained_dynamics_failed",
        WbcError::Model(_) => "model_error",
        WbcError::NotControllable(_) => "not_controllable",
        WbcError::TaskSingular { .. } => "task_singular",
        WbcError::MissingReference { .. } => "missing_reference",
        WbcError::NonFinite => "non_finite",
        WbcError::BadSettings => "bad_settings",
        WbcError::SingularKkt => "singular_kkt",
    }
}

impl Workload for WbcRun {
    const NAME: &'static str = "wbc";

    fn steps(&self) -> usize {
        scenario::SAMPLES
    }

    fn prepare(&mut self, k: usize) -> bool {
        if self.tasks.is_none() {
            return false;
        }
        let time = Real::from_f64(k as f64 * scenario::DT);
        for (task, reference) in self.references.iter_mut().enumerate() {
            match self.trajectory.reference(task, time) {
                Some(r) => *reference = r,
                None => return false,
            }
        }
        self.stage = k;
        k < crate::nominal::STAGES.len()
    }

    fn step(&mut self, _k: usize) -> StepReport {
        let Some(tasks) = &self.tasks else {
            return StepReport::failed("bad_tasks");
        };
        let Some((q, qd)) = crate::nominal::state(self.stage) else {
            return StepReport::failed("no_stage");
        };
        let q = nalgebra::SVector::<Real, NQ>::from_column_slice(q);
        let qd = nalgebra::SVector::<Real, NQ>::from_column_slice(qd);
        match self.wbc.compute(
            &ScorpioReduced,
            tasks,
            &self.references,
            &q,
            &qd,
            &self.settings,
        ) {
            Ok(gamma) => {
                for (out, value) in self.torque.iter_mut().zip(gamma.iter()) {
                    *out = *value;
                }
                StepReport {
                    status: "solved",
                    iterations: 0,
                    ok: true,
                }
            }
            Err(error) => StepReport::failed(error_name(&error)),
        }
    }

    fn outputs(&self) -> &[Real] {
        &self.torque
    }
}

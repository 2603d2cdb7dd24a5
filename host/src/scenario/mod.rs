//! A scenario: robot, tasks, references, initial state, timing, plant and MPC settings.
//!
//! [`Scenario::paper`] is the paper's §IV scenario, built from the definitions the MPC and the
//! firmware share (`hmpc_core::mpc::scorpio`): Scorpio with a rigid wrist ([`ScorpioReduced`],
//! 8 joints, 4 actuated, 4 loop rows) starts at rest at `PAPER_INITIAL`; two tasks, wrist
//! (x, y) ≫ elbow (x, z), follow straight lines over `[0, 0.8] s`; the controller is sampled
//! every `Δt = 0.01 s` (80 steps). Any other scenario comes from a file ([`mod@file`]).

pub mod file;
pub mod set;

use crate::plant::PlantSettings;
use crate::run::{Run, Sample};
use hmpc_core::model::RobotModel;
use hmpc_core::models::ScorpioReduced;
use hmpc_core::mpc::controller::MpcSettings;
use hmpc_core::mpc::nominal_table::NominalTable;
use hmpc_core::mpc::scorpio;
use hmpc_core::nominal::{NominalSettings, NominalStage};
use hmpc_core::task::{TaskSet, TaskTrajectory};
use hmpc_core::waypoints::Waypoints;
use hmpc_core::wbc::WbcSettings;
use nalgebra::SVector;

/// Most waypoints a task's reference may have in a scenario.
pub const MAX_WAYPOINTS: usize = 32;

/// The task references of a scenario with `K` tasks.
pub type Trajectory<const K: usize> = Waypoints<f64, K, MAX_WAYPOINTS>;

/// The paper scenario's sizes, from its controller's layout ([`scorpio::np10`], declared with
/// `hmpc_core::mpc_types!`): joints `NQ`, actuated `NA`, constraint rows `NC`, `K` tasks.
pub use hmpc_core::mpc::scorpio::np10::{K, NA, NC, NQ};
/// Priority index of the paper's wrist task (highest).
pub const WRIST: usize = 0;
/// Priority index of the paper's elbow task.
pub const ELBOW: usize = 1;

/// The paper's scenario type.
pub type PaperScenario = Scenario<ScorpioReduced, NQ, NA, NC, K>;

/// A scenario of robot `R` (`NQ` joints, `NA` actuated, `NC` constraint rows) with `K` tasks.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario<R, const NQ: usize, const NA: usize, const NC: usize, const K: usize> {
    /// Scenario name (`"paper"`, or the file's `name`).
    pub name: String,
    /// The robot.
    pub model: R,
    /// Tasks, highest priority first.
    pub tasks: TaskSet<f64, K>,
    /// Task references.
    pub trajectory: Trajectory<K>,
    /// Initial joint positions.
    pub q0: SVector<f64, NQ>,
    /// Initial joint velocities.
    pub qd0: SVector<f64, NQ>,
    /// Control period `Δt`, seconds.
    pub dt: f64,
    /// Number of control steps (`N`).
    pub steps: usize,
    /// Plant settings.
    pub plant: PlantSettings,
    /// The MPC's horizon `N_p` (the controller layout must have it).
    pub horizon: usize,
    /// The WBC's settings: the WBC controller, the nominal's WBC and the MPC's fallback.
    pub wbc: WbcSettings<f64>,
    /// The MPC's nominal generator (its `dt` the control period, its `wbc` the one above).
    pub nominal: NominalSettings<f64>,
    /// The MPC's settings (its torque limit and safety bounds serve the WBC too).
    pub mpc: MpcSettings<f64, NA>,
    /// When the MPC's plans take effect.
    pub schedule: crate::mpc_run::Schedule,
    /// Faults injected into the run, by control period.
    pub faults: Vec<Fault>,
    /// Measurement noise.
    pub noise: crate::run::Noise,
}

/// A fault of a run (`[[fault]]` in a scenario file, where each kind is documented).
pub type Fault = file::FaultEntry;

impl Fault {
    /// The control period it happens at (from which it applies, for a saturation).
    pub fn sample(&self) -> usize {
        match *self {
            Fault::Spike { sample, .. }
            | Fault::Nan { sample, .. }
            | Fault::Stuck { sample, .. }
            | Fault::Drop { sample }
            | Fault::TorqueSaturation { sample, .. } => sample,
        }
    }
}

impl PaperScenario {
    /// The paper's §IV scenario.
    pub fn paper() -> Self {
        // One definition of the paper's tasks and references, shared with the MPC and firmware.
        // The construction is static and valid (the tests run it); an error would leave the
        // task set empty rather than panic.
        let tasks = scorpio::paper_tasks::<f64>().unwrap_or_else(|_| TaskSet::new());
        let line = scorpio::paper_trajectory::<f64>();
        let mut trajectory = Trajectory::new();
        for k in 0..K {
            // Two waypoints per task: the same straight line, the same arithmetic.
            let _ = trajectory.push(k, line.t0, line.start[k]);
            let _ = trajectory.push(k, line.tf, line.end[k]);
        }
        Self {
            name: "paper".into(),
            model: ScorpioReduced,
            tasks,
            trajectory,
            q0: SVector::from(ScorpioReduced::PAPER_INITIAL),
            qd0: SVector::zeros(),
            dt: scorpio::DT,
            steps: scorpio::SAMPLES,
            plant: PlantSettings::default(),
            horizon: scorpio::np10::NP,
            wbc: WbcSettings::default(),
            nominal: NominalSettings::with_period(scorpio::DT),
            mpc: scorpio::paper_settings(),
            schedule: crate::mpc_run::Schedule::Instant,
            faults: Vec::new(),
            noise: crate::run::Noise::default(),
        }
    }
}

impl<R, const NQ: usize, const NA: usize, const NC: usize, const K: usize>
    Scenario<R, NQ, NA, NC, K>
where
    R: RobotModel<NQ, NA, NC>,
{
    /// The MPC's view of nominal `stages` of this scenario: its tasks and references, sample 0
    /// at t = 0, its control period.
    pub fn nominal_table<'a>(
        &'a self,
        stages: &'a [NominalStage<f64, NQ, NA, NC, K>],
    ) -> NominalTable<'a, f64, Trajectory<K>, NQ, NA, NC, K> {
        NominalTable {
            stages,
            tasks: &self.tasks,
            trajectory: &self.trajectory,
            t0: 0.0,
            dt: self.dt,
        }
    }

    /// Desired task positions at `t`, per task, selected coordinates.
    pub fn desired(&self, t: f64) -> Vec<Vec<f64>> {
        self.tasks
            .tasks()
            .iter()
            .enumerate()
            .map(|(k, task)| match self.trajectory.reference(k, t) {
                Some(r) => r.position.as_slice()[..task.dim()].to_vec(),
                None => vec![0.0; task.dim()],
            })
            .collect()
    }

    /// Actual task positions at `q`, per task, selected coordinates.
    pub fn actual(&self, q: &SVector<f64, NQ>) -> Result<Vec<Vec<f64>>, String> {
        self.tasks
            .tasks()
            .iter()
            .map(|task| {
                let p = self
                    .model
                    .frame_position(task.frame, q)
                    .map_err(|e| format!("task '{}': {e:?}", task.name))?;
                Ok(task.select(&p).as_slice()[..task.dim()].to_vec())
            })
            .collect()
    }

    /// Task names, by priority.
    pub fn task_names(&self) -> Vec<String> {
        self.tasks
            .tasks()
            .iter()
            .map(|t| t.name.to_string())
            .collect()
    }

    /// Axis names of each task, e.g. `[["x", "y"], ["x", "z"]]`.
    pub fn axis_names(&self) -> Vec<Vec<&'static str>> {
        self.tasks
            .tasks()
            .iter()
            .map(|t| t.axes().iter().map(|a| a.name()).collect())
            .collect()
    }

    /// The sample at time `t` of state `(q, q̇)` under command `gamma`.
    pub fn sample(
        &self,
        t: f64,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
        gamma: &SVector<f64, NA>,
        loop_residual: f64,
    ) -> Result<Sample, String> {
        Ok(Sample {
            t,
            q: q.as_slice().to_vec(),
            qd: qd.as_slice().to_vec(),
            gamma: gamma.as_slice().to_vec(),
            desired: self.desired(t),
            actual: self.actual(q)?,
            loop_residual,
        })
    }

    /// The run record of `samples` by `controller` on this scenario.
    pub fn record(&self, controller: &str, samples: Vec<Sample>, max_loop_residual: f64) -> Run {
        Run {
            controller: controller.to_string(),
            scenario: self.name.clone(),
            task_names: self.task_names(),
            axis_names: self.axis_names(),
            samples,
            max_loop_residual,
            steps: self.steps,
            faults_injected: 0,
            rejected_samples: 0,
            torque_limit: self.mpc.torque_limit.map(|l| l.as_slice().to_vec()),
        }
    }
}

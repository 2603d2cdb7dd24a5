//! The paper's §IV scenario and the closed-loop runner every controller shares.
//!
//! Scorpio with a rigid wrist ([`ScorpioReduced`], 8 joints, 4 actuated, 4 loop rows) starts at
//! rest at `PAPER_INITIAL`. Two tasks, wrist (x, y) ≫ elbow (x, z), follow straight lines over
//! `[0, 0.8] s`; the controller is sampled every `Δt = 0.01 s` (80 steps) with zero-order hold
//! on the nonlinear constrained [`Plant`].
//!
//! A controller is anything implementing [`Controller`]; [`run`] records the same
//! [`Sample`]s for every controller, so metrics and plots compare them on equal terms.

#![allow(clippy::needless_range_loop)] // fixed-size task × axis tables read clearer indexed

use crate::plant::{Plant, PlantError, PlantSettings};
use hmpc_core::model::RobotModel;
use hmpc_core::models::ScorpioReduced;
use hmpc_core::mpc::nominal_table::NominalTable;
use hmpc_core::mpc::scorpio;
use hmpc_core::nominal::NominalStage;
use hmpc_core::task::{LinearTrajectory, TaskSet, TaskTrajectory};
use hmpc_core::wbc::{Wbc, WbcSettings};
use nalgebra::{SVector, Vector3};

/// The paper scenario's robot and task sizes, from its controller's layout
/// ([`scorpio::np10`], declared with `hmpc_core::mpc_types!`): joints `NQ`, actuated `NA`,
/// constraint rows `NC`, and `K` tasks.
pub use hmpc_core::mpc::scorpio::np10::{K, NA, NC, NQ};
/// Rows per task in the recorded samples: the most any task of the layout has.
pub const TASK_DIM: usize = hmpc_core::mpc::layout::max_task_rows(scorpio::np10::TASK_ROWS);
/// Priority index of the wrist task (highest).
pub const WRIST: usize = 0;
/// Priority index of the elbow task.
pub const ELBOW: usize = 1;

/// A scenario: robot, tasks, references, initial state, timing and plant settings.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Scenario name (`"paper"`).
    pub name: &'static str,
    /// The robot.
    pub model: ScorpioReduced,
    /// Tasks, highest priority first.
    pub tasks: TaskSet<f64, K>,
    /// Task references.
    pub trajectory: LinearTrajectory<f64, K>,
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
}

impl Scenario {
    /// The MPC's view of nominal `stages` of this scenario: its tasks and references, sample 0
    /// at t = 0, its control period.
    pub fn nominal_table<'a>(
        &'a self,
        stages: &'a [NominalStage<f64, NQ, NA, NC, K>],
    ) -> NominalTable<'a, f64, LinearTrajectory<f64, K>, NQ, NA, NC, K> {
        NominalTable {
            stages,
            tasks: &self.tasks,
            trajectory: &self.trajectory,
            t0: 0.0,
            dt: self.dt,
        }
    }

    /// The paper's §IV scenario.
    pub fn paper() -> Self {
        // One definition of the paper's tasks and references, shared with the MPC and firmware.
        // The construction is static and valid (the tests run it); an error would leave the
        // task set empty rather than panic.
        let tasks = scorpio::paper_tasks::<f64>().unwrap_or_else(|_| TaskSet::new());
        let trajectory = scorpio::paper_trajectory::<f64>();
        Self {
            name: "paper",
            model: ScorpioReduced,
            tasks,
            trajectory,
            q0: SVector::from(ScorpioReduced::PAPER_INITIAL),
            qd0: SVector::zeros(),
            dt: 0.01,
            steps: 80,
            plant: PlantSettings::default(),
        }
    }

    /// Scenario by name; the error lists the known names.
    pub fn by_name(name: &str) -> Result<Self, String> {
        match name {
            "paper" => Ok(Self::paper()),
            other => Err(format!("unknown scenario '{other}' (known: paper)")),
        }
    }

    /// Desired task positions at `t`, per task, selected coordinates.
    pub fn desired(&self, t: f64) -> [[f64; TASK_DIM]; K] {
        let mut out = [[0.0; TASK_DIM]; K];
        for (k, row) in out.iter_mut().enumerate() {
            if let Some(r) = self.trajectory.reference(k, t) {
                row.copy_from_slice(&r.position.as_slice()[..TASK_DIM]);
            }
        }
        out
    }

    /// Actual task positions at `q`, per task, selected coordinates.
    pub fn actual(&self, q: &SVector<f64, NQ>) -> Result<[[f64; TASK_DIM]; K], String> {
        let mut out = [[0.0; TASK_DIM]; K];
        for (k, task) in self.tasks.tasks().iter().enumerate() {
            let p = self
                .model
                .frame_position(task.frame, q)
                .map_err(|e| format!("task '{}': {e:?}", task.name))?;
            let s = task.select(&p);
            if let Some(row) = out.get_mut(k) {
                row.copy_from_slice(&s.as_slice()[..TASK_DIM]);
            }
        }
        Ok(out)
    }

    /// Task names, by priority.
    pub fn task_names(&self) -> [&'static str; K] {
        let mut names = [""; K];
        for (k, t) in self.tasks.tasks().iter().enumerate() {
            if let Some(n) = names.get_mut(k) {
                *n = t.name;
            }
        }
        names
    }

    /// Axis names of each task, e.g. `[["x", "y"], ["x", "z"]]`.
    pub fn axis_names(&self) -> [[&'static str; TASK_DIM]; K] {
        let mut names = [[""; TASK_DIM]; K];
        for (k, t) in self.tasks.tasks().iter().enumerate() {
            for (r, a) in t.axes().iter().enumerate().take(TASK_DIM) {
                names[k][r] = a.name();
            }
        }
        names
    }
}

/// A feedback controller for a [`Scenario`]: the plug-in point for WBC and MPC.
pub trait Controller {
    /// Short name used in reports (`"wbc"`, `"mpc"`).
    fn name(&self) -> &str;
    /// Called once before a run (build nominal trajectories, warm starts, …).
    fn reset(&mut self, scenario: &Scenario) -> Result<(), String>;
    /// The torque `Γ` to hold over `[t, t + Δt)` for control step `step` at plant state
    /// `(q, q̇)`.
    fn command(
        &mut self,
        scenario: &Scenario,
        step: usize,
        t: f64,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) -> Result<SVector<f64, NA>, String>;
}

/// The hierarchical WBC of the paper's §II as a [`Controller`].
#[derive(Clone, Debug, Default)]
pub struct WbcController {
    wbc: Wbc<f64, NQ, NA, NC, K>,
    /// WBC settings.
    pub settings: WbcSettings<f64>,
}

impl WbcController {
    /// A WBC with default settings (exact, undamped).
    pub fn new() -> Self {
        Self::default()
    }
}

impl Controller for WbcController {
    fn name(&self) -> &str {
        "wbc"
    }

    fn reset(&mut self, _scenario: &Scenario) -> Result<(), String> {
        Ok(())
    }

    fn command(
        &mut self,
        scenario: &Scenario,
        _step: usize,
        t: f64,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) -> Result<SVector<f64, NA>, String> {
        let mut refs = [hmpc_core::task::TaskReference::at_rest(Vector3::zeros()); K];
        for (k, r) in refs.iter_mut().enumerate() {
            *r = scenario
                .trajectory
                .reference(k, t)
                .ok_or_else(|| format!("no reference for task {k}"))?;
        }
        self.wbc
            .compute(
                &scenario.model,
                &scenario.tasks,
                &refs,
                q,
                qd,
                &self.settings,
            )
            .copied()
            .map_err(|e| format!("WBC failed at t = {t:.3} s: {e:?}"))
    }
}

/// One control sample of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Time, seconds.
    pub t: f64,
    /// Joint positions, rad.
    pub q: [f64; NQ],
    /// Joint velocities, rad/s.
    pub qd: [f64; NQ],
    /// Command held from this sample on (the final sample repeats the last command), N·m.
    pub gamma: [f64; NA],
    /// Desired task positions, m.
    pub desired: [[f64; TASK_DIM]; K],
    /// Actual task positions, m.
    pub actual: [[f64; TASK_DIM]; K],
    /// `‖f_c(q)‖`, m.
    pub loop_residual: f64,
}

impl Sample {
    /// Task error `x^d − x`, per task and axis, m.
    pub fn error(&self) -> [[f64; TASK_DIM]; K] {
        let mut e = [[0.0; TASK_DIM]; K];
        for k in 0..K {
            for r in 0..TASK_DIM {
                e[k][r] = self.desired[k][r] - self.actual[k][r];
            }
        }
        e
    }

    /// `‖e_k‖` per task, m.
    pub fn error_norm(&self) -> [f64; K] {
        let e = self.error();
        let mut n = [0.0; K];
        for k in 0..K {
            n[k] = e[k].iter().map(|v| v * v).sum::<f64>().sqrt();
        }
        n
    }
}

/// The record of one closed-loop run.
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    /// Controller name.
    pub controller: String,
    /// Scenario name.
    pub scenario: String,
    /// Task names by priority.
    pub task_names: [&'static str; K],
    /// Axis names per task.
    pub axis_names: [[&'static str; TASK_DIM]; K],
    /// Samples at `t_i = i Δt`, `i = 0..=N`.
    pub samples: Vec<Sample>,
    /// Largest loop residual at any plant step, m.
    pub max_loop_residual: f64,
    /// Control steps taken (`N`).
    pub steps: usize,
}

/// Runs `controller` on `scenario` in closed loop with the plant. `progress(i, N)` is called
/// after every control step.
pub fn run(
    scenario: &Scenario,
    controller: &mut dyn Controller,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Run, String> {
    let plant_error = |e: PlantError| format!("plant: {e}");
    let mut plant = Plant::new(scenario.model, scenario.q0, scenario.qd0, scenario.plant)
        .map_err(plant_error)?;
    controller.reset(scenario)?;
    let mut samples = Vec::with_capacity(scenario.steps + 1);
    let mut last = SVector::<f64, NA>::zeros();
    for i in 0..=scenario.steps {
        let t = i as f64 * scenario.dt;
        let (q, qd) = (*plant.q(), *plant.qd());
        if i < scenario.steps {
            last = controller.command(scenario, i, t, &q, &qd)?;
            if !last.iter().all(|v| v.is_finite()) {
                return Err(format!(
                    "controller '{}' returned a non-finite torque at t = {t:.3} s",
                    controller.name()
                ));
            }
        }
        samples.push(Sample {
            t,
            q: q.into(),
            qd: qd.into(),
            gamma: last.into(),
            desired: scenario.desired(t),
            actual: scenario.actual(&q)?,
            loop_residual: plant.loop_residual_norm(),
        });
        if i < scenario.steps {
            plant.advance(&last, scenario.dt).map_err(plant_error)?;
            progress(i + 1, scenario.steps);
        }
    }
    Ok(Run {
        controller: controller.name().to_string(),
        scenario: scenario.name.to_string(),
        task_names: scenario.task_names(),
        axis_names: scenario.axis_names(),
        samples,
        max_loop_residual: plant.max_loop_residual(),
        steps: scenario.steps,
    })
}

impl Run {
    /// The time series as CSV: `t`, `q0..`, `qd0..`, `gamma0..`, then per task and axis the
    /// desired and actual position and the error (`wrist_x_desired`, `wrist_x_actual`,
    /// `wrist_x_error`, …), then `loop_residual`. SI units (m, rad, rad/s, N·m, s).
    pub fn to_csv(&self) -> String {
        let mut header: Vec<String> = vec!["t".into()];
        header.extend((0..NQ).map(|i| format!("q{i}")));
        header.extend((0..NQ).map(|i| format!("qd{i}")));
        header.extend((0..NA).map(|i| format!("gamma{i}")));
        for k in 0..K {
            for r in 0..TASK_DIM {
                let base = format!("{}_{}", self.task_names[k], self.axis_names[k][r]);
                header.push(format!("{base}_desired"));
                header.push(format!("{base}_actual"));
                header.push(format!("{base}_error"));
            }
        }
        header.push("loop_residual".into());
        let mut out = header.join(",");
        out.push('\n');
        for s in &self.samples {
            let mut row: Vec<String> = vec![format!("{:.6}", s.t)];
            row.extend(
                s.q.iter()
                    .chain(s.qd.iter())
                    .chain(s.gamma.iter())
                    .map(|v| format!("{v:.9e}")),
            );
            let e = s.error();
            for k in 0..K {
                for r in 0..TASK_DIM {
                    row.push(format!("{:.9e}", s.desired[k][r]));
                    row.push(format!("{:.9e}", s.actual[k][r]));
                    row.push(format!("{:.9e}", e[k][r]));
                }
            }
            row.push(format!("{:.3e}", s.loop_residual));
            out += &row.join(",");
            out.push('\n');
        }
        out
    }
}

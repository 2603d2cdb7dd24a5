//! The closed-loop runner every controller shares: a [`Controller`] is sampled every `Δt` with
//! zero-order hold on the nonlinear constrained [`Plant`], and [`run`] records the same
//! [`Sample`]s for every controller, so metrics and plots compare them on equal terms.
//!
//! The records are sized at run time (one robot's joints and tasks), so metrics, CSVs and
//! figures serve every robot of the CLI.

use crate::plant::{Plant, PlantError};
use crate::scenario::Scenario;
use hmpc_core::model::RobotModel;
use nalgebra::SVector;

/// A feedback controller for a [`Scenario`] of a robot with `NQ` joints, `NA` actuated,
/// `NC` constraint rows and `K` tasks: the plug-in point for WBC and MPC.
pub trait Controller<R, const NQ: usize, const NA: usize, const NC: usize, const K: usize> {
    /// Short name used in reports (`"wbc"`, `"mpc"`).
    fn name(&self) -> &str;
    /// Called once before a run (build nominal trajectories, warm starts, …).
    fn reset(&mut self, scenario: &Scenario<R, NQ, NA, NC, K>) -> Result<(), String>;
    /// The torque `Γ` to hold over `[t, t + Δt)` for control step `step` at plant state
    /// `(q, q̇)`.
    fn command(
        &mut self,
        scenario: &Scenario<R, NQ, NA, NC, K>,
        step: usize,
        t: f64,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) -> Result<SVector<f64, NA>, String>;
}

/// One control sample of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Time, seconds.
    pub t: f64,
    /// Joint positions, rad (m for a prismatic joint).
    pub q: Vec<f64>,
    /// Joint velocities.
    pub qd: Vec<f64>,
    /// Command held from this sample on (the final sample repeats the last command), N·m.
    pub gamma: Vec<f64>,
    /// Desired task positions per task and axis, m.
    pub desired: Vec<Vec<f64>>,
    /// Actual task positions per task and axis, m.
    pub actual: Vec<Vec<f64>>,
    /// `‖f_c(q)‖`, m.
    pub loop_residual: f64,
}

impl Sample {
    /// Task error `x^d − x`, per task and axis, m.
    pub fn error(&self) -> Vec<Vec<f64>> {
        self.desired
            .iter()
            .zip(&self.actual)
            .map(|(d, a)| d.iter().zip(a).map(|(d, a)| d - a).collect())
            .collect()
    }

    /// `‖e_k‖` per task, m.
    pub fn error_norm(&self) -> Vec<f64> {
        self.error()
            .iter()
            .map(|e| e.iter().map(|v| v * v).sum::<f64>().sqrt())
            .collect()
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
    pub task_names: Vec<String>,
    /// Axis names per task.
    pub axis_names: Vec<Vec<&'static str>>,
    /// Samples at `t_i = i Δt`, `i = 0..=N`.
    pub samples: Vec<Sample>,
    /// Largest loop residual at any plant step, m.
    pub max_loop_residual: f64,
    /// Control steps taken (`N`).
    pub steps: usize,
}

/// Runs `controller` on `scenario` in closed loop with the plant. `progress(i, N)` is called
/// after every control step.
pub fn run<R, const NQ: usize, const NA: usize, const NC: usize, const K: usize>(
    scenario: &Scenario<R, NQ, NA, NC, K>,
    controller: &mut dyn Controller<R, NQ, NA, NC, K>,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Run, String>
where
    R: RobotModel<NQ, NA, NC> + Copy,
{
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
        samples.push(scenario.sample(t, &q, &qd, &last, plant.loop_residual_norm())?);
        if i < scenario.steps {
            plant.advance(&last, scenario.dt).map_err(plant_error)?;
            progress(i + 1, scenario.steps);
        }
    }
    Ok(scenario.record(controller.name(), samples, plant.max_loop_residual()))
}

impl Run {
    /// The time series as CSV: `t`, `q0..`, `qd0..`, `gamma0..`, then per task and axis the
    /// desired and actual position and the error (`wrist_x_desired`, `wrist_x_actual`,
    /// `wrist_x_error`, …), then `loop_residual`. SI units (m, rad, rad/s, N·m, s).
    pub fn to_csv(&self) -> String {
        let first = self.samples.first();
        let count = |f: fn(&Sample) -> usize| first.map_or(0, f);
        let mut header: Vec<String> = vec!["t".into()];
        header.extend((0..count(|s| s.q.len())).map(|i| format!("q{i}")));
        header.extend((0..count(|s| s.qd.len())).map(|i| format!("qd{i}")));
        header.extend((0..count(|s| s.gamma.len())).map(|i| format!("gamma{i}")));
        for (task, axes) in self.task_names.iter().zip(&self.axis_names) {
            for axis in axes {
                let base = format!("{task}_{axis}");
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
            for ((desired, actual), error) in s.desired.iter().zip(&s.actual).zip(s.error()) {
                for ((d, a), e) in desired.iter().zip(actual).zip(error) {
                    row.push(format!("{d:.9e}"));
                    row.push(format!("{a:.9e}"));
                    row.push(format!("{e:.9e}"));
                }
            }
            row.push(format!("{:.3e}", s.loop_residual));
            out += &row.join(",");
            out.push('\n');
        }
        out
    }
}

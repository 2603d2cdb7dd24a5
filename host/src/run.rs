//! The closed-loop runner every controller shares: a [`Controller`] is sampled every `Δt` with
//! zero-order hold on the nonlinear constrained [`Plant`], and [`run`] records the same
//! [`Sample`]s for every controller, so metrics and plots compare them on equal terms.
//!
//! The records are sized at run time (one robot's joints and tasks), so metrics, CSVs and
//! figures serve every robot of the CLI.

use crate::plant::{Plant, PlantError};
use crate::scenario::{Fault, Scenario};
use hmpc_core::model::RobotModel;
use hmpc_core::safety::SafetyCounters;
use nalgebra::SVector;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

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
    /// The torque for control step `step` when its sample did not arrive (the safe output).
    fn missing_sample(
        &mut self,
        scenario: &Scenario<R, NQ, NA, NC, K>,
        step: usize,
        t: f64,
    ) -> Result<SVector<f64, NA>, String>;
    /// What the controller's safety layer counted.
    fn safety(&self) -> SafetyCounters;
}

/// Gaussian measurement noise on `q` and `q̇`, seeded (the same run twice gives the same
/// samples).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Noise {
    /// σ on each joint position (rad or m).
    pub sigma_q: f64,
    /// σ on each joint velocity (rad/s or m/s).
    pub sigma_qd: f64,
    /// Seed.
    pub seed: u64,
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
    /// Faults injected into the measurements or the drives.
    pub faults_injected: usize,
    /// Samples the controller's safety layer rejected (missing ones included).
    pub rejected_samples: u32,
    /// The torque limit of each actuated joint, if the scenario has one.
    pub torque_limit: Option<Vec<f64>>,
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
    let mut faults = Faults::new(&scenario.faults, scenario.noise);
    let mut samples = Vec::with_capacity(scenario.steps + 1);
    let mut last = SVector::<f64, NA>::zeros();
    for i in 0..=scenario.steps {
        let t = i as f64 * scenario.dt;
        let (q, qd) = (*plant.q(), *plant.qd());
        if i < scenario.steps {
            last = match faults.measure(i, &q, &qd) {
                Some((mq, mqd)) => controller.command(scenario, i, t, &mq, &mqd)?,
                None => controller.missing_sample(scenario, i, t)?,
            };
            if !last.iter().all(|v| v.is_finite()) {
                return Err(format!(
                    "controller '{}' returned a non-finite torque at t = {t:.3} s",
                    controller.name()
                ));
            }
        }
        samples.push(scenario.sample(t, &q, &qd, &last, plant.loop_residual_norm())?);
        if i < scenario.steps {
            let applied = faults.drives(&last);
            plant.advance(&applied, scenario.dt).map_err(plant_error)?;
            progress(i + 1, scenario.steps);
        }
    }
    let mut record = scenario.record(controller.name(), samples, plant.max_loop_residual());
    record.faults_injected = faults.injected;
    record.rejected_samples = controller.safety().rejected_samples;
    Ok(record)
}

/// The scenario's faults as the run applies them: to the measurement the controller gets and
/// to the torque the drives deliver (the plant's own state stays true).
struct Faults<'a> {
    faults: &'a [Fault],
    stuck: Option<(usize, Vec<f64>, Vec<f64>)>,
    saturation: Option<f64>,
    injected: usize,
    noise: Noise,
    rng: ChaCha8Rng,
}

impl<'a> Faults<'a> {
    fn new(faults: &'a [Fault], noise: Noise) -> Self {
        Self {
            faults,
            stuck: None,
            saturation: None,
            injected: 0,
            noise,
            rng: ChaCha8Rng::seed_from_u64(noise.seed),
        }
    }

    /// `value` plus a Gaussian sample of standard deviation `sigma` (nothing drawn for 0).
    fn noisy(&mut self, value: f64, sigma: f64) -> f64 {
        if sigma > 0.0 {
            let n: f64 = self.rng.sample(StandardNormal);
            value + sigma * n
        } else {
            value
        }
    }

    /// What the sensors report at period `i` for the true state `(q, q̇)` (`None`: nothing).
    fn measure<const NQ: usize>(
        &mut self,
        i: usize,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) -> Option<(SVector<f64, NQ>, SVector<f64, NQ>)> {
        let (mut mq, mut mqd) = (*q, *qd);
        let (sq, sqd) = (self.noise.sigma_q, self.noise.sigma_qd);
        for j in 0..NQ {
            mq[j] = self.noisy(mq[j], sq);
            mqd[j] = self.noisy(mqd[j], sqd);
        }
        if let Some((until, hq, hqd)) = &self.stuck {
            if i <= *until {
                mq = SVector::from_column_slice(hq);
                mqd = SVector::from_column_slice(hqd);
            } else {
                self.stuck = None;
            }
        }
        let mut missing = false;
        for fault in self.faults.iter().filter(|f| f.sample() == i) {
            let mut set = |coordinate: usize, f: &dyn Fn(f64) -> f64| {
                if coordinate < NQ {
                    mq[coordinate] = f(mq[coordinate]);
                } else if coordinate < 2 * NQ {
                    mqd[coordinate - NQ] = f(mqd[coordinate - NQ]);
                }
            };
            match *fault {
                Fault::Spike {
                    coordinate, value, ..
                } => set(coordinate, &|v| v + value),
                Fault::Nan { coordinate, .. } => set(coordinate, &|_| f64::NAN),
                Fault::Stuck { samples, .. } => {
                    self.stuck =
                        Some((i + samples, mq.as_slice().to_vec(), mqd.as_slice().to_vec()))
                }
                Fault::Drop { .. } => missing = true,
                Fault::TorqueSaturation { limit, .. } => self.saturation = Some(limit),
            }
            self.injected += 1;
        }
        (!missing).then_some((mq, mqd))
    }

    /// The torque the drives deliver for `command` (a saturation applies from its sample on).
    fn drives<const NA: usize>(&self, command: &SVector<f64, NA>) -> SVector<f64, NA> {
        match self.saturation {
            Some(limit) => command.map(|v| v.clamp(-limit, limit)),
            None => *command,
        }
    }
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

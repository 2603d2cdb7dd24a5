//! Scenario files: TOML, every key documented in the README's "Scenario files" section.
//!
//! [`ScenarioFile`] is the file as written (parsed with serde; an unknown key is refused with
//! its name and line); [`ScenarioFile::build`] checks it against a robot and turns it into a
//! [`Scenario`]. Every default equals the paper's settings (`hmpc_core::mpc::scorpio`), so
//! `scenarios/paper.toml` only has to state the scenario itself.

use super::{Scenario, Trajectory};
use crate::plant::PlantSettings;
use crate::robots::KnownRobot;
use hmpc_core::linearise::{CostForm, LinearisationSettings, TaskWeight};
use hmpc_core::mpc::condense::{CondenseSettings, HierarchyMode};
use hmpc_core::mpc::controller::MpcSettings;
use hmpc_core::nominal::NominalSettings;
use hmpc_core::safety::SafetySettings;
use hmpc_core::task::{Axis, Task, TaskSet, MAX_TASK_DIM};
use hmpc_core::wbc::WbcSettings;
use nalgebra::SVector;
use serde::Deserialize;

/// A scenario file.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Name used in reports.
    pub name: String,
    /// Robot: a model the CLI knows (`scorpio-reduced`, `panda`).
    pub robot: String,
    /// Length of the run, seconds (a whole number of control periods).
    pub duration: f64,
    /// Control period `Δt`, seconds.
    pub control_period: f64,
    /// Initial state.
    pub initial: Initial,
    /// Tasks, highest priority first.
    pub tasks: Vec<TaskEntry>,
    /// The MPC.
    #[serde(default)]
    pub mpc: MpcEntry,
    /// Torque and velocity limits.
    #[serde(default)]
    pub limits: Limits,
    /// The WBC (the WBC controller, the nominal's WBC and the MPC's fallback).
    #[serde(default)]
    pub wbc: WbcEntry,
    /// The MPC's nominal (inverse kinematics along the references).
    #[serde(default)]
    pub nominal: NominalEntry,
    /// The simulated plant.
    #[serde(default)]
    pub plant: PlantEntry,
    /// Plausibility bounds of a measured sample.
    #[serde(default)]
    pub safety: SafetyEntry,
    /// Faults injected into the run.
    #[serde(default, rename = "fault")]
    pub faults: Vec<FaultEntry>,
    /// The robustness study's grid.
    #[serde(default)]
    pub study: StudyEntry,
}

/// `[safety]`: plausibility bounds of a measured sample (`hmpc_core::safety`).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SafetyEntry {
    /// How far past its URDF range a joint may be measured, rad or m.
    pub position_margin: f64,
    /// A velocity is implausible beyond this multiple of the joint's URDF limit.
    pub velocity_factor: f64,
    /// Largest loop-closure residual of a plausible sample, m.
    pub loop_residual: f64,
    /// Rejections in a row ridden through before a sensor fault.
    pub max_consecutive_rejections: u32,
}

impl Default for SafetyEntry {
    fn default() -> Self {
        let d = SafetySettings::<f64>::default();
        Self {
            position_margin: d.position_margin,
            velocity_factor: d.velocity_factor,
            loop_residual: d.loop_residual,
            max_consecutive_rejections: d.max_consecutive_rejections,
        }
    }
}

/// One `[[fault]]`: what goes wrong, and when (`sample`, a control-period index).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "snake_case")]
pub enum FaultEntry {
    /// Adds `value` to measured coordinate `coordinate` of `[q; q̇]` at `sample`.
    Spike {
        /// Control period.
        sample: usize,
        /// Index into `[q; q̇]`.
        coordinate: usize,
        /// Added value (rad, m, rad/s).
        value: f64,
    },
    /// Measured coordinate `coordinate` reads NaN at `sample`.
    Nan {
        /// Control period.
        sample: usize,
        /// Index into `[q; q̇]`.
        coordinate: usize,
    },
    /// The whole measurement holds its value of `sample` for `samples` more periods.
    Stuck {
        /// Control period.
        sample: usize,
        /// Periods held.
        samples: usize,
    },
    /// No measurement arrives at `sample`.
    Drop {
        /// Control period.
        sample: usize,
    },
    /// From `sample` on, the drives deliver at most `limit` (N·m) on every joint, whatever the
    /// command.
    TorqueSaturation {
        /// Control period.
        sample: usize,
        /// The drives' torque limit.
        limit: f64,
    },
}

/// `[nominal]`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct NominalEntry {
    /// IK iterations per sample (1 is the paper's single step).
    pub newton_iterations: usize,
    /// Further iterations on the constraints and the top task alone.
    pub top_task_iterations: usize,
    /// Damping of the lower tasks' pseudo-inverses, relative to their Gram matrices.
    pub lower_task_damping: f64,
}

impl Default for NominalEntry {
    fn default() -> Self {
        let d = NominalSettings::<f64>::with_period(1.0);
        Self {
            newton_iterations: d.newton_iterations,
            top_task_iterations: d.top_task_iterations,
            lower_task_damping: d.lower_task_damping,
        }
    }
}

/// `[wbc]`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct WbcEntry {
    /// Damping of every task below the first, relative to its Gram matrix.
    pub lower_task_damping: f64,
    /// Joint damping `K_d` in the tasks' null space, 1/s (0: off; damps a redundant robot's
    /// self-motion).
    pub joint_damping: f64,
}

impl Default for WbcEntry {
    fn default() -> Self {
        let d = WbcSettings::<f64>::default();
        Self {
            lower_task_damping: d.lower_task_damping,
            joint_damping: d.joint_damping,
        }
    }
}

/// `[initial]`: a named configuration of the model or explicit joint positions, and velocities.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    /// A configuration the model names (`paper-initial`, `ready`).
    pub configuration: Option<String>,
    /// Joint positions, one per joint of `q`.
    pub q: Option<Vec<f64>>,
    /// Joint velocities (zero when absent).
    pub qd: Option<Vec<f64>>,
}

/// A Cartesian axis as written in a file.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum AxisName {
    /// Base-frame x.
    X,
    /// Base-frame y.
    Y,
    /// Base-frame z.
    Z,
}

impl From<AxisName> for Axis {
    fn from(a: AxisName) -> Self {
        match a {
            AxisName::X => Axis::X,
            AxisName::Y => Axis::Y,
            AxisName::Z => Axis::Z,
        }
    }
}

/// A gain: one number for every axis, or one per axis.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum PerAxis {
    /// The same value on every axis.
    All(f64),
    /// One value per axis.
    Each(Vec<f64>),
}

impl PerAxis {
    fn values(&self, axes: usize, key: &str) -> Result<Vec<f64>, String> {
        match self {
            PerAxis::All(v) => Ok(vec![*v; axes]),
            PerAxis::Each(v) if v.len() == axes => Ok(v.clone()),
            PerAxis::Each(v) => Err(format!("{key}: {} values for {axes} axes", v.len())),
        }
    }
}

/// One `[[tasks]]` entry.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TaskEntry {
    /// Name used in reports and CSV columns.
    pub name: String,
    /// A task frame of the model.
    pub frame: String,
    /// Controlled axes of the frame's origin, 1 to 3 of `x`, `y`, `z`.
    pub axes: Vec<AxisName>,
    /// Proportional gain `K_p` (1/s²).
    pub kp: PerAxis,
    /// Derivative gain `K_v` (1/s).
    pub kv: PerAxis,
    /// Weight of the task in the MPC's cost (default 1).
    #[serde(default = "one")]
    pub weight: f64,
    /// The reference: waypoints with strictly increasing times, straight lines between them.
    pub waypoints: Vec<WaypointEntry>,
}

/// One waypoint of a task's reference.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WaypointEntry {
    /// Time, seconds.
    pub t: f64,
    /// Position on the task's axes, m.
    pub position: Vec<f64>,
}

/// How the MPC's cost expands the task error (`mpc.cost_form`).
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum CostFormName {
    /// The exact first-order expansion (default).
    #[default]
    Exact,
    /// The paper's (31)–(32).
    Paper,
}

/// The hierarchy constraints (`mpc.hierarchy`).
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum HierarchyName {
    /// Elastic constraints with penalty `hierarchy_penalty` (default).
    #[default]
    On,
    /// Hard constraints.
    Hard,
    /// No hierarchy constraints: the weights alone order the tasks.
    Off,
}

/// `[mpc]`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct MpcEntry {
    /// Horizon `N_p` (a layout of the CLI must have it).
    pub horizon: usize,
    /// Re-plan period `N_e`, control periods (1 ≤ `N_e` ≤ `N_p`).
    pub replan_period: usize,
    /// `exact` or `paper`.
    pub cost_form: CostFormName,
    /// `on` (elastic), `hard` or `off`.
    pub hierarchy: HierarchyName,
    /// The elastic hierarchy's strength: penalty `ρ` on its slack.
    pub hierarchy_penalty: f64,
    /// Margin `m` of the hierarchy (`0` weak, `> 0` strong), m².
    pub hierarchy_margin: f64,
    /// Multiplier of the terminal cost.
    pub terminal_weight: f64,
    /// Regularisation `μ` on every input deviation.
    pub input_regularisation: f64,
    /// Weight on the joint-velocity change each input deviation causes over its stage
    /// (prices a redundant robot's self-motion; 0: off).
    pub velocity_increment_weight: f64,
    /// Weight `W_c` on the constraint force.
    pub force_weight: f64,
    /// Baumgarte rate of the linearised loop closure, 1/s.
    pub baumgarte: f64,
    /// When a plan takes effect: `instant` (the paper's) or `real-time` (`N_e` samples after
    /// the sample it starts from, as the firmware's control loop runs it).
    pub schedule: crate::mpc_run::Schedule,
}

impl Default for MpcEntry {
    fn default() -> Self {
        let paper = hmpc_core::mpc::scorpio::paper_settings::<f64, 0>();
        let penalty = match paper.condense.hierarchy {
            HierarchyMode::Elastic { penalty } => penalty,
            _ => 1e2,
        };
        Self {
            horizon: hmpc_core::mpc::scorpio::np10::NP,
            replan_period: paper.execution_steps,
            cost_form: CostFormName::Exact,
            hierarchy: HierarchyName::On,
            hierarchy_penalty: penalty,
            hierarchy_margin: paper.condense.hierarchy_margin,
            terminal_weight: paper.condense.terminal_weight,
            input_regularisation: paper.condense.input_regularisation,
            velocity_increment_weight: paper.condense.velocity_increment_weight,
            force_weight: paper.force_weight,
            baumgarte: paper.linearisation.baumgarte,
            schedule: crate::mpc_run::Schedule::Instant,
        }
    }
}

/// A torque limit: the model's (`"model"`, from the URDF), one value for every actuated joint,
/// or one per actuated joint.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum TorqueLimit {
    /// `"model"`.
    Named(String),
    /// The same limit on every actuated joint, N·m.
    All(f64),
    /// One limit per actuated joint, N·m.
    Each(Vec<f64>),
}

/// `[limits]` (none by default).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// Torque limits of the drives: the MPC's input bounds, the clamp of every torque.
    pub torque: Option<TorqueLimit>,
    /// A factor on `torque` (default 1; the robustness study sweeps it).
    #[serde(default = "one")]
    pub torque_scale: f64,
    /// `|q̇_j| ≤ velocity` on every predicted state, rad/s (needs a layout with velocity rows).
    pub velocity: Option<f64>,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            torque: None,
            torque_scale: 1.0,
            velocity: None,
        }
    }
}

/// `[plant]`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PlantEntry {
    /// RK4 step, seconds.
    pub step: f64,
    /// Baumgarte natural frequency of the loop closure, rad/s (0 disables).
    pub baumgarte_frequency: f64,
    /// Project the state onto the constraint manifold after every step.
    pub projection: bool,
    /// Every link's mass and inertia times this, in the plant only (1: the model's).
    pub mass_scale: f64,
    /// A point mass (kg) carried by `payload_frame`, in the plant only.
    pub payload: f64,
    /// The task frame carrying the payload (default: the first task's).
    pub payload_frame: Option<String>,
    /// Measurement noise: Gaussian, σ on each joint position (rad or m).
    pub noise_q: f64,
    /// Measurement noise: σ on each joint velocity (rad/s or m/s).
    pub noise_qd: f64,
    /// Seed of the noise.
    pub noise_seed: u64,
}

impl Default for PlantEntry {
    fn default() -> Self {
        let d = PlantSettings::default();
        Self {
            step: d.step,
            baumgarte_frequency: d.baumgarte_frequency,
            projection: d.projection,
            mass_scale: 1.0,
            payload: 0.0,
            payload_frame: None,
            noise_q: 0.0,
            noise_qd: 0.0,
            noise_seed: 0,
        }
    }
}

/// One value of the study's torque-limit axis: `"none"` or a factor on the URDF's limits.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum LimitScale {
    /// `"none"`.
    Named(String),
    /// A factor on the URDF's effort limits.
    Scale(f64),
}

/// `[study]`: the grid of `hmpc study robustness` (every combination is run).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct StudyEntry {
    /// Payloads at the first task's frame, kg.
    pub payload: Vec<f64>,
    /// Factors on every link's mass and inertia.
    pub mass_scale: Vec<f64>,
    /// Measurement noise levels `[σ_q, σ_q̇]` (rad, rad/s).
    pub noise: Vec<[f64; 2]>,
    /// Torque limits: `"none"` or a factor on the URDF's effort limits.
    pub torque_limit: Vec<LimitScale>,
    /// Seed of the noise (each grid point derives its own from it).
    pub seed: u64,
}

impl Default for StudyEntry {
    fn default() -> Self {
        Self {
            payload: vec![0.0, 1.0, 2.0],
            mass_scale: vec![0.8, 1.0, 1.2],
            noise: vec![[0.0, 0.0], [1e-4, 1e-3], [1e-3, 1e-2]],
            torque_limit: vec![
                LimitScale::Named("none".into()),
                LimitScale::Scale(1.0),
                LimitScale::Scale(0.6),
            ],
            seed: 1,
        }
    }
}

fn one() -> f64 {
    1.0
}

/// A name that lives as long as the program: task names are `&'static str` in the core, and a
/// file is read once per run.
fn leak(name: &str) -> &'static str {
    Box::leak(name.to_string().into_boxed_str())
}

fn positive(key: &str, v: f64) -> Result<f64, String> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("{key} = {v}: must be positive and finite"))
    }
}

fn nonnegative(key: &str, v: f64) -> Result<f64, String> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(format!("{key} = {v}: must be non-negative and finite"))
    }
}

fn vector<const N: usize>(key: &str, v: &[f64]) -> Result<SVector<f64, N>, String> {
    if v.len() != N {
        return Err(format!("{key}: {} values, the robot needs {N}", v.len()));
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(format!("{key}.{i} = {}: not finite", v[i]));
    }
    Ok(SVector::from_column_slice(v))
}

impl ScenarioFile {
    /// Parses `text` (the file's contents); `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self, String> {
        toml::from_str(text).map_err(|e| format!("{origin}: {e}"))
    }

    /// Rows of each task, highest priority first (what a controller layout must match).
    pub fn task_rows(&self) -> Vec<usize> {
        self.tasks.iter().map(|t| t.axes.len()).collect()
    }

    /// Number of control steps: `duration / control_period`, which must be whole.
    pub fn steps(&self) -> Result<usize, String> {
        let dt = positive("control_period", self.control_period)?;
        let duration = positive("duration", self.duration)?;
        let steps = (duration / dt).round();
        if (steps * dt - duration).abs() > 1e-9 * duration || steps > 1e7 {
            return Err(format!(
                "duration = {duration}: not a whole number of control periods of {dt} s"
            ));
        }
        Ok(steps as usize)
    }

    /// The scenario on robot `R` with `K` tasks.
    pub fn build<R, const NQ: usize, const NA: usize, const NC: usize, const K: usize>(
        &self,
    ) -> Result<Scenario<R, NQ, NA, NC, K>, String>
    where
        R: KnownRobot<NQ, NA, NC>,
    {
        let model = R::default();
        if self.robot != R::NAME {
            return Err(format!("robot = \"{}\": expected {}", self.robot, R::NAME));
        }
        if self.tasks.len() != K {
            return Err(format!(
                "tasks: {} tasks, the controllers of {} take {K}",
                self.tasks.len(),
                R::NAME
            ));
        }
        let mut tasks = TaskSet::new();
        let mut trajectory = Trajectory::new();
        for (k, entry) in self.tasks.iter().enumerate() {
            let key = format!("tasks.{k}");
            let frame = R::TASK_FRAMES
                .iter()
                .position(|f| *f == entry.frame)
                .ok_or_else(|| {
                    format!(
                        "{key}.frame = \"{}\": not a task frame of {} (known: {})",
                        entry.frame,
                        R::NAME,
                        R::TASK_FRAMES.join(", ")
                    )
                })?;
            let axes: Vec<Axis> = entry.axes.iter().map(|&a| a.into()).collect();
            let dim = axes.len();
            let kp = entry.kp.values(dim, &format!("{key}.kp"))?;
            let kv = entry.kv.values(dim, &format!("{key}.kv"))?;
            let task = Task::new(leak(&entry.name), frame, &axes, &kp, &kv)
                .map_err(|e| format!("{key}: {e:?} (axes, kp, kv)"))?
                .with_weight(entry.weight)
                .map_err(|_| format!("{key}.weight = {}: must be ≥ 0", entry.weight))?;
            tasks.push(task).map_err(|e| format!("{key}: {e:?}"))?;
            if entry.waypoints.is_empty() {
                return Err(format!("{key}.waypoints: a task needs at least one"));
            }
            for (w, point) in entry.waypoints.iter().enumerate() {
                let wkey = format!("{key}.waypoints.{w}");
                if point.position.len() != dim {
                    return Err(format!(
                        "{wkey}.position: {} values for {dim} axes",
                        point.position.len()
                    ));
                }
                let mut p = SVector::<f64, MAX_TASK_DIM>::zeros();
                p.as_mut_slice()[..dim].copy_from_slice(&point.position);
                trajectory
                    .push(k, point.t, p)
                    .map_err(|e| format!("{wkey}: {e:?}"))?;
            }
        }
        let q0 = match (&self.initial.configuration, &self.initial.q) {
            (Some(name), None) => SVector::from(R::configuration(name).ok_or_else(|| {
                format!(
                    "initial.configuration = \"{name}\": not a configuration of {} (known: {})",
                    R::NAME,
                    R::configuration_names().join(", ")
                )
            })?),
            (None, Some(q)) => vector::<NQ>("initial.q", q)?,
            _ => return Err("initial: give exactly one of configuration and q".into()),
        };
        let qd0 = match &self.initial.qd {
            Some(qd) => vector::<NQ>("initial.qd", qd)?,
            None => SVector::zeros(),
        };
        let dt = positive("control_period", self.control_period)?;
        let steps = self.steps()?;
        let plant = PlantSettings {
            step: positive("plant.step", self.plant.step)?,
            baumgarte_frequency: nonnegative(
                "plant.baumgarte_frequency",
                self.plant.baumgarte_frequency,
            )?,
            projection: self.plant.projection,
            mismatch: crate::plant::Mismatch {
                mass_scale: positive("plant.mass_scale", self.plant.mass_scale)?,
                payload: nonnegative("plant.payload", self.plant.payload)?,
                payload_frame: match &self.plant.payload_frame {
                    // No payload: the frame does not matter (0, as `Mismatch::NONE`).
                    None if self.plant.payload == 0.0 => 0,
                    None => tasks.tasks().first().map_or(0, |t| t.frame),
                    Some(name) => {
                        R::TASK_FRAMES
                            .iter()
                            .position(|f| f == name)
                            .ok_or_else(|| {
                                format!(
                            "plant.payload_frame = \"{name}\": not a task frame of {} (known: {})",
                            R::NAME,
                            R::TASK_FRAMES.join(", ")
                        )
                            })?
                    }
                },
            },
        };
        let noise = crate::run::Noise {
            sigma_q: nonnegative("plant.noise_q", self.plant.noise_q)?,
            sigma_qd: nonnegative("plant.noise_qd", self.plant.noise_qd)?,
            seed: self.plant.noise_seed,
        };
        let wbc = WbcSettings {
            lower_task_damping: nonnegative("wbc.lower_task_damping", self.wbc.lower_task_damping)?,
            joint_damping: nonnegative("wbc.joint_damping", self.wbc.joint_damping)?,
            ..WbcSettings::default()
        };
        if self.nominal.newton_iterations == 0 {
            return Err("nominal.newton_iterations = 0: must be at least 1".into());
        }
        let nominal = NominalSettings {
            newton_iterations: self.nominal.newton_iterations,
            top_task_iterations: self.nominal.top_task_iterations,
            lower_task_damping: nonnegative(
                "nominal.lower_task_damping",
                self.nominal.lower_task_damping,
            )?,
            wbc,
            ..NominalSettings::with_period(dt)
        };
        for (i, fault) in self.faults.iter().enumerate() {
            let key = format!("fault.{i}");
            match *fault {
                FaultEntry::Spike { coordinate, .. } | FaultEntry::Nan { coordinate, .. }
                    if coordinate >= 2 * NQ =>
                {
                    return Err(format!(
                        "{key}.coordinate = {coordinate}: [q; q̇] has {} entries",
                        2 * NQ
                    ))
                }
                FaultEntry::Spike { value, .. } if value.is_nan() => {
                    return Err(format!("{key}.value: NaN (use kind = \"nan\")"))
                }
                FaultEntry::TorqueSaturation { limit, .. } => {
                    positive(&format!("{key}.limit"), limit)?;
                }
                _ => {}
            }
            if fault.sample() >= steps {
                return Err(format!(
                    "{key}.sample = {}: the run has {steps} control periods",
                    fault.sample()
                ));
            }
        }
        Ok(Scenario {
            name: self.name.clone(),
            model,
            tasks,
            trajectory,
            q0,
            qd0,
            dt,
            steps,
            plant,
            horizon: self.mpc.horizon,
            wbc,
            nominal,
            mpc: self.mpc_settings::<R, NQ, NA, NC>(dt, wbc)?,
            schedule: self.mpc.schedule,
            faults: self.faults.clone(),
            noise,
        })
    }

    fn mpc_settings<R, const NQ: usize, const NA: usize, const NC: usize>(
        &self,
        dt: f64,
        wbc: WbcSettings<f64>,
    ) -> Result<MpcSettings<f64, NA>, String>
    where
        R: KnownRobot<NQ, NA, NC>,
    {
        let m = &self.mpc;
        if m.horizon == 0 {
            return Err("mpc.horizon = 0: must be at least 1".into());
        }
        if m.replan_period == 0 || m.replan_period > m.horizon {
            return Err(format!(
                "mpc.replan_period = {}: must be in 1..={} (the horizon)",
                m.replan_period, m.horizon
            ));
        }
        let hierarchy = match m.hierarchy {
            HierarchyName::On => HierarchyMode::Elastic {
                penalty: positive("mpc.hierarchy_penalty", m.hierarchy_penalty)?,
            },
            HierarchyName::Hard => HierarchyMode::Hard,
            HierarchyName::Off => HierarchyMode::Off,
        };
        let torque_limit = match &self.limits.torque {
            None => None,
            Some(TorqueLimit::Named(n)) if n == "model" => Some(SVector::from(R::TORQUE_LIMITS)),
            Some(TorqueLimit::Named(n)) => {
                return Err(format!(
                "limits.torque = \"{n}\": expected \"model\", a number or one per actuated joint"
            ))
            }
            Some(TorqueLimit::All(v)) => Some(SVector::repeat(positive("limits.torque", *v)?)),
            Some(TorqueLimit::Each(v)) => {
                let limits = vector::<NA>("limits.torque", v)?;
                for (i, l) in limits.iter().enumerate() {
                    positive(&format!("limits.torque.{i}"), *l)?;
                }
                Some(limits)
            }
        };
        let scale = positive("limits.torque_scale", self.limits.torque_scale)?;
        let torque_limit = torque_limit.map(|l: SVector<f64, NA>| l * scale);
        let velocity_limit = match self.limits.velocity {
            Some(v) => Some(positive("limits.velocity", v)?),
            None => None,
        };
        Ok(MpcSettings {
            linearisation: LinearisationSettings {
                dt,
                baumgarte: nonnegative("mpc.baumgarte", m.baumgarte)?,
                cost_form: match m.cost_form {
                    CostFormName::Exact => CostForm::Exact,
                    CostFormName::Paper => CostForm::Paper,
                },
                weight: TaskWeight::PerTask,
            },
            condense: CondenseSettings {
                input_regularisation: positive("mpc.input_regularisation", m.input_regularisation)?,
                velocity_increment_weight: nonnegative(
                    "mpc.velocity_increment_weight",
                    m.velocity_increment_weight,
                )?,
                terminal_weight: nonnegative("mpc.terminal_weight", m.terminal_weight)?,
                hierarchy,
                hierarchy_margin: nonnegative("mpc.hierarchy_margin", m.hierarchy_margin)?,
                velocity_limit,
            },
            force_weight: nonnegative("mpc.force_weight", m.force_weight)?,
            execution_steps: m.replan_period,
            torque_limit,
            wbc,
            safety: SafetySettings {
                position_margin: nonnegative(
                    "safety.position_margin",
                    self.safety.position_margin,
                )?,
                velocity_factor: positive("safety.velocity_factor", self.safety.velocity_factor)?,
                loop_residual: positive("safety.loop_residual", self.safety.loop_residual)?,
                max_consecutive_rejections: self.safety.max_consecutive_rejections,
            },
        })
    }
}

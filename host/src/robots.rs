//! The robots and controller layouts of the CLI, and the one place a scenario file meets them.
//!
//! A controller's sizes are compile-time constants (`hmpc_core::mpc_types!`), a scenario file is
//! read at run time: [`simulate_file`] matches the file's robot, horizon and limits against the
//! layouts compiled here and runs the one that fits, and refuses a file no layout fits, naming
//! the key and the layouts there are. Adding a robot to the CLI is three steps (README, "Adding
//! a robot"): generate its model into `hmpc_core::models`, [`known_robot!`](crate::known_robot) it, and declare its
//! layouts in [`simulate_file`]'s table.

use crate::cli::runner::run_with_progress;
use crate::mpc_run::{CheckedSolver, Mode, MpcController, MpcRun, MpcStats, PaperMpcController};
use crate::run::Run;
use crate::scenario::file::ScenarioFile;
use crate::scenario::{PaperScenario, Scenario};
use crate::wbc_run::WbcController;
use hmpc_core::model::RobotModel;
use hmpc_core::models::{Panda, ScorpioReduced};
use hmpc_core::mpc::scorpio;
use std::path::PathBuf;

/// What a scenario file's robot must provide beyond its dynamics: the named configurations and
/// the actuators' torque limits of its URDF (what `[initial]` and `limits.torque = "model"`
/// read).
pub trait KnownRobot<const NQ: usize, const NA: usize, const NC: usize>:
    RobotModel<NQ, NA, NC> + Copy + Default
{
    /// The URDF's effort limit of each actuated joint (infinite where it gives none), N·m.
    const TORQUE_LIMITS: [f64; NA];
    /// The configurations the model names, e.g. `("ready", q)`.
    fn configurations() -> &'static [(&'static str, [f64; NQ])];

    /// The configuration called `name`.
    fn configuration(name: &str) -> Option<[f64; NQ]> {
        Self::configurations()
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, q)| *q)
    }

    /// The names of [`Self::configurations`].
    fn configuration_names() -> Vec<&'static str> {
        Self::configurations().iter().map(|(n, _)| *n).collect()
    }
}

/// Implements [`KnownRobot`] for a generated model from its generated constants.
#[macro_export]
macro_rules! known_robot {
    ($robot:ty) => {
        impl $crate::robots::KnownRobot<{ <$robot>::NQ }, { <$robot>::NA }, { <$robot>::NC }>
            for $robot
        {
            const TORQUE_LIMITS: [f64; <$robot>::NA] = <$robot>::EFFORT_LIMITS;
            fn configurations() -> &'static [(&'static str, [f64; <$robot>::NQ])] {
                &<$robot>::CONFIGURATIONS
            }
        }
    };
}

known_robot!(ScorpioReduced);
known_robot!(Panda);

hmpc_core::mpc_types! {
    /// Scorpio, `N_p = 10`, wrist (x, y) ≫ elbow (x, z), with joint-velocity rows.
    pub mod scorpio_np10_velocity {
        robot: ScorpioReduced,
        horizon: 10,
        task_rows: [2, 2],
        stage: eliminated,
        velocity_limits: true,
    }
}

hmpc_core::mpc_types! {
    /// The Panda, `N_p = 10`, end effector (x, y, z) ≫ elbow (x, y).
    pub mod panda_np10 {
        robot: Panda,
        horizon: 10,
        task_rows: [3, 2],
        stage: eliminated,
    }
}

hmpc_core::mpc_types! {
    /// The Panda, `N_p = 5`.
    pub mod panda_np5 {
        robot: Panda,
        horizon: 5,
        task_rows: [3, 2],
        stage: eliminated,
    }
}

hmpc_core::mpc_types! {
    /// The Panda, `N_p = 10`, with joint-velocity rows.
    pub mod panda_np10_velocity {
        robot: Panda,
        horizon: 10,
        task_rows: [3, 2],
        stage: eliminated,
        velocity_limits: true,
    }
}

/// What to run on a scenario.
#[derive(Clone, Debug, PartialEq)]
pub enum Job {
    /// The hierarchical WBC.
    Wbc,
    /// The MPC.
    Mpc {
        /// Closed loop or the paper's open loop.
        mode: Mode,
        /// Solve every QCQP with Clarabel too.
        check: bool,
        /// Write every QCQP to this directory.
        export: Option<PathBuf>,
    },
}

impl Job {
    /// The MPC in closed loop, no Clarabel check, no export (what the studies and tests run).
    pub fn closed_loop_mpc() -> Self {
        Job::Mpc {
            mode: Mode::ClosedLoop,
            check: false,
            export: None,
        }
    }
}

/// A finished run and, for the MPC, its statistics.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The samples.
    pub run: Run,
    /// The MPC's statistics (`None` for the WBC).
    pub mpc: Option<MpcStats>,
}

/// Why a scenario did not run.
#[derive(Clone, Debug, PartialEq)]
pub enum SimulateError {
    /// The scenario is not valid or no layout fits it (named): a usage error.
    Scenario(String),
    /// The run failed.
    Run(String),
}

impl std::fmt::Display for SimulateError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SimulateError::Scenario(e) | SimulateError::Run(e) => f.write_str(e),
        }
    }
}

/// Runs `job` on `scenario`; `mpc` builds the controller of its layout when the job is the MPC.
pub fn simulate<R, C, const NQ: usize, const NA: usize, const NC: usize, const K: usize>(
    scenario: &Scenario<R, NQ, NA, NC, K>,
    job: &Job,
    mpc: impl FnOnce(&Scenario<R, NQ, NA, NC, K>, bool, Option<PathBuf>) -> C,
    quiet: bool,
) -> Result<Outcome, SimulateError>
where
    R: RobotModel<NQ, NA, NC> + Copy,
    C: MpcRun<R, NQ, NA, NC, K>,
{
    let failed = SimulateError::Run;
    match job {
        Job::Wbc => {
            let mut wbc = WbcController::<NQ, NA, NC, K>::new();
            wbc.settings = scenario.wbc;
            let run = run_with_progress(scenario, &mut wbc, quiet).map_err(failed)?;
            Ok(Outcome { run, mpc: None })
        }
        Job::Mpc {
            mode,
            check,
            export,
        } => {
            if let Some(dir) = export {
                std::fs::create_dir_all(dir)
                    .map_err(|e| failed(format!("--export-qcqp {}: {e}", dir.display())))?;
            }
            let mut controller = mpc(scenario, *check, export.clone());
            let run = match mode {
                Mode::ClosedLoop => run_with_progress(scenario, &mut controller, quiet),
                Mode::PaperOpenLoop => controller.run_open_loop(scenario),
            }
            .map_err(failed)?;
            let stats = controller.stats();
            if let Some(e) = &stats.solver.export_error {
                return Err(failed(format!("--export-qcqp: {e}")));
            }
            Ok(Outcome {
                run,
                mpc: Some(stats),
            })
        }
    }
}

/// The MPC of layout module `$l` for a scenario, with the hmpc solver.
macro_rules! layout_mpc {
    ($l:path) => {{
        use $l as l;
        |scenario: &Scenario<l::Robot, { l::NQ }, { l::NA }, { l::NC }, { l::K }>,
         check: bool,
         export: Option<PathBuf>| {
            MpcController::new(
                Box::new(l::Mpc::<f64>::new(scenario.mpc, scenario.tasks.clone())),
                CheckedSolver::new(
                    Box::new(l::Solver::<f64>::new(scorpio::solver_settings())),
                    check,
                    export,
                ),
            )
            .with_schedule(scenario.schedule)
        }
    }};
}

/// Runs `$job` on `$file` with layout module `$l`.
macro_rules! run_layout {
    ($l:path, $file:expr, $job:expr, $quiet:expr) => {{
        use $l as l;
        let scenario: Scenario<l::Robot, { l::NQ }, { l::NA }, { l::NC }, { l::K }> =
            $file.build().map_err(SimulateError::Scenario)?;
        if !matches!($job, Job::Wbc) && $file.task_rows() != l::TASK_ROWS {
            return Err(SimulateError::Scenario(format!(
                "tasks: axes per task {:?}; the MPC layouts of {} take {:?}",
                $file.task_rows(),
                $file.robot,
                l::TASK_ROWS
            )));
        }
        simulate(&scenario, $job, layout_mpc!($l), $quiet)
    }};
}

/// The dispatch table, written once: the robots (with the layout whose sizes the WBC uses) and
/// the MPC layouts `(robot, horizon, velocity rows) => module`.
macro_rules! dispatch {
    (
        $file:expr, $job:expr, $quiet:expr;
        robots: [$($robot:literal => $wbc:path),+ $(,)?];
        layouts: [$(($r:literal, $np:literal, $v:literal) => $l:path),+ $(,)?] $(;)?
    ) => {{
        let (file, job, quiet) = ($file, $job, $quiet);
        let robots: &[&str] = &[$($robot),+];
        if !robots.contains(&file.robot.as_str()) {
            return Err(SimulateError::Scenario(format!(
                "robot = \"{}\": not a robot of the CLI (known: {})",
                file.robot,
                robots.join(", ")
            )));
        }
        match job {
            Job::Wbc => match file.robot.as_str() {
                $($robot => run_layout!($wbc, file, job, quiet),)+
                _ => unreachable_robot(),
            },
            Job::Mpc { .. } => {
                let velocity = file.limits.velocity.is_some();
                match (file.robot.as_str(), file.mpc.horizon, velocity) {
                    $(($r, $np, $v) => run_layout!($l, file, job, quiet),)+
                    (robot, horizon, velocity) => {
                        let layouts: &[(&str, usize, bool)] = &[$(($r, $np, $v)),+];
                        Err(no_layout(layouts, robot, horizon, velocity))
                    }
                }
            }
        }
    }};
}

fn unreachable_robot() -> Result<Outcome, SimulateError> {
    Err(SimulateError::Scenario(
        "robot: not a robot of the CLI".into(),
    ))
}

fn no_layout(
    layouts: &[(&str, usize, bool)],
    robot: &str,
    horizon: usize,
    velocity: bool,
) -> SimulateError {
    let with = |v: bool| if v { " with limits.velocity" } else { "" };
    let known: Vec<String> = layouts
        .iter()
        .filter(|l| l.0 == robot)
        .map(|l| format!("horizon {}{}", l.1, with(l.2)))
        .collect();
    SimulateError::Scenario(format!(
        "mpc.horizon = {horizon}{}: no MPC layout of {robot} in this build (there are: {}; \
         README, \"Adding a robot\", says how to add one)",
        with(velocity),
        known.join(", ")
    ))
}

/// Runs `job` on the scenario `file` describes, with the compiled layout that fits it.
pub fn simulate_file(
    file: &ScenarioFile,
    job: &Job,
    quiet: bool,
) -> Result<Outcome, SimulateError> {
    dispatch! {
        file, job, quiet;
        robots: [
            "scorpio-reduced" => scorpio::np10,
            "panda" => panda_np10,
        ];
        layouts: [
            ("scorpio-reduced", 5, false) => scorpio::np5,
            ("scorpio-reduced", 10, false) => scorpio::np10,
            ("scorpio-reduced", 20, false) => scorpio::np20,
            ("scorpio-reduced", 10, true) => scorpio_np10_velocity,
            ("panda", 5, false) => panda_np5,
            ("panda", 10, false) => panda_np10,
            ("panda", 10, true) => panda_np10_velocity,
        ];
    }
}

/// The paper's MPC ([`scorpio::np10`]) on the built-in paper scenario.
pub fn paper_mpc(
    scenario: &PaperScenario,
    check: bool,
    export: Option<PathBuf>,
) -> PaperMpcController {
    layout_mpc!(scorpio::np10)(scenario, check, export)
}

/// Runs `job` on the built-in paper scenario ([`PaperScenario::paper`]).
pub fn simulate_paper(job: &Job, quiet: bool) -> Result<Outcome, SimulateError> {
    simulate(&PaperScenario::paper(), job, paper_mpc, quiet)
}

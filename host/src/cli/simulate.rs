//! `hmpc simulate`: one controller on a scenario, closed loop with the nonlinear plant.
//!
//! `hmpc simulate --scenario FILE|paper --controller wbc|mpc [--set KEY=VALUE]… [--out DIR]
//! [--json] [--quiet] [--mode closed-loop|paper-open-loop] [--export-qcqp DIR]` prints a summary
//! (or, with `--json`, one JSON object: `controller`, `max_abs_error`, `accumulated_error_norm`,
//! `accumulated_error_norm_by_task`, `hierarchy_held_fraction`, `max_loop_residual`, `steps`,
//! and for the MPC the keys of [`crate::cli::simulate_mpc::summary_json`]) and with `--out`
//! writes `DIR/<controller>.csv` and the figures. `paper` is the built-in paper scenario
//! (`scenarios/paper.toml` is the same as a file); `--set` overrides a key of a file. A bad
//! scenario, key or value exits with status 2, naming it.

use crate::cli::runner::{check_out_dir, write_outputs};
use crate::cli::simulate_mpc::summary_json;
use crate::metrics::Metrics;
use crate::mpc_run::Mode;
use crate::robots::{simulate_file, simulate_paper, Job, SimulateError};
use crate::scenario::set;
use std::path::PathBuf;
use std::process::ExitCode;

/// The controllers of `--controller`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ControllerKind {
    /// The hierarchical whole-body controller.
    Wbc,
    /// The hierarchical MPC (Algorithm 1).
    Mpc,
}

/// Arguments of `hmpc simulate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Controller.
    #[arg(long, value_enum, default_value_t = ControllerKind::Wbc)]
    pub controller: ControllerKind,
    /// Scenario: a scenario file (TOML), or `paper` for the built-in paper scenario.
    #[arg(long, default_value = "paper")]
    pub scenario: String,
    /// Override a key of the scenario file: a dotted path and a TOML value, e.g.
    /// `mpc.horizon=5`, `tasks.0.kp=60`, `mpc.hierarchy=off` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Directory for the CSV time series and the figures (PNG and SVG).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print one JSON object instead of the text summary.
    #[arg(long)]
    pub json: bool,
    /// No progress line.
    #[arg(long)]
    pub quiet: bool,
    /// MPC only: re-plan from the measured plant state, or from the QCQP's own prediction
    /// (the paper's Algorithm 1).
    #[arg(long, value_enum, default_value_t = Mode::ClosedLoop)]
    pub mode: Mode,
    /// MPC only: write every QCQP of the run to DIR, one `hmpc qcqp solve` file per solve.
    #[arg(long, value_name = "DIR")]
    pub export_qcqp: Option<PathBuf>,
}

impl Args {
    fn job(&self) -> Result<Job, SimulateError> {
        match self.controller {
            ControllerKind::Mpc => Ok(Job::Mpc {
                mode: self.mode,
                check: false,
                export: self.export_qcqp.clone(),
            }),
            ControllerKind::Wbc if self.mode != Mode::ClosedLoop || self.export_qcqp.is_some() => {
                Err(SimulateError::Scenario(
                    "--mode and --export-qcqp apply to --controller mpc only".into(),
                ))
            }
            ControllerKind::Wbc => Ok(Job::Wbc),
        }
    }
}

fn execute(args: &Args) -> Result<(), SimulateError> {
    let job = args.job()?;
    if let Some(dir) = &args.out {
        check_out_dir(dir).map_err(SimulateError::Scenario)?;
    }
    let outcome = if args.scenario == "paper" {
        if !args.set.is_empty() {
            return Err(SimulateError::Scenario(
                "--set changes a scenario file: use --scenario scenarios/paper.toml, the paper \
                 scenario as a file"
                    .into(),
            ));
        }
        simulate_paper(&job, args.quiet)?
    } else {
        let file = set::load_file(std::path::Path::new(&args.scenario), &args.set)
            .map_err(SimulateError::Scenario)?;
        simulate_file(&file, &job, args.quiet)?
    };
    let run = &outcome.run;
    let output = |r: Result<(), String>| r.map_err(SimulateError::Run);
    match &outcome.mpc {
        Some(stats) if args.json => {
            output(crate::outln!("{}", summary_json(run, stats, args.mode)))?
        }
        Some(stats) => {
            output(crate::out!("{}", Metrics::of(run).summary()))?;
            output(crate::outln!("  mode = {}", args.mode.name()))?;
            output(crate::outln!("  {}", stats.to_json()))?;
            if let Some(dir) = &args.export_qcqp {
                output(crate::outln!(
                    "wrote {} QCQP files to {}",
                    stats.solver.exported,
                    dir.display()
                ))?;
            }
        }
        None if args.json => output(crate::outln!("{}", Metrics::of(run).to_json()))?,
        None => output(crate::out!("{}", Metrics::of(run).summary()))?,
    }
    if let Some(dir) = &args.out {
        write_outputs(&[run], dir, args.json).map_err(SimulateError::Run)?;
    }
    Ok(())
}

/// Runs `hmpc simulate`.
pub fn run(args: Args) -> ExitCode {
    match execute(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(SimulateError::Scenario(e)) => {
            eprintln!("hmpc simulate: {e}");
            ExitCode::from(2)
        }
        Err(SimulateError::Run(e)) => {
            eprintln!("hmpc simulate: {e}");
            ExitCode::FAILURE
        }
    }
}

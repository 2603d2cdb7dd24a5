//! `hmpc simulate`: one controller on a scenario, closed loop with the nonlinear plant.
//!
//! `hmpc simulate --controller wbc|mpc --scenario paper [--out DIR] [--json] [--quiet]
//! [--mode closed-loop|paper-open-loop] [--export-qcqp DIR]` prints a summary (or, with
//! `--json`, one JSON object: `controller`, `max_abs_error`, `accumulated_error_norm`,
//! `accumulated_error_norm_by_task`, `hierarchy_held_fraction`, `max_loop_residual`, `steps`,
//! and for the MPC the keys of [`crate::cli::simulate_mpc::summary_json`]) and with `--out`
//! writes `DIR/<controller>.csv` and the figures.

use crate::cli::runner::{run_with_progress, write_outputs};
use crate::cli::simulate_mpc::{simulate_mpc, summary_json};
use crate::metrics::Metrics;
use crate::mpc_run::{Mode, MpcController};
use crate::scenario::{Controller, Scenario, WbcController};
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

impl ControllerKind {
    /// The controller, with the paper's settings.
    pub fn build(self) -> Result<Box<dyn Controller>, String> {
        Ok(match self {
            Self::Wbc => Box::new(WbcController::new()),
            Self::Mpc => Box::new(MpcController::new(
                hmpc_core::mpc::scorpio::paper_settings(),
                false,
                None,
            )?),
        })
    }
}

/// Arguments of `hmpc simulate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Controller.
    #[arg(long, value_enum, default_value_t = ControllerKind::Wbc)]
    pub controller: ControllerKind,
    /// Scenario: paper.
    #[arg(long, default_value = "paper")]
    pub scenario: String,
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

fn execute(args: &Args) -> Result<(), String> {
    let scenario = Scenario::by_name(&args.scenario)?;
    let run = match args.controller {
        ControllerKind::Mpc => {
            let (run, mpc) = simulate_mpc(
                &scenario,
                args.mode,
                false,
                args.export_qcqp.clone(),
                args.quiet,
            )?;
            if args.json {
                crate::outln!("{}", summary_json(&run, &mpc, args.mode))?;
            } else {
                crate::out!("{}", Metrics::of(&run).summary())?;
                crate::outln!("  mode = {}", args.mode.name())?;
                crate::outln!("  {}", mpc.stats_json())?;
                if let Some(dir) = &args.export_qcqp {
                    crate::outln!(
                        "wrote {} QCQP files to {}",
                        mpc.solver.exported,
                        dir.display()
                    )?;
                }
            }
            run
        }
        ControllerKind::Wbc => {
            if args.mode != Mode::ClosedLoop || args.export_qcqp.is_some() {
                return Err("--mode and --export-qcqp apply to --controller mpc only".into());
            }
            let mut controller = args.controller.build()?;
            let run = run_with_progress(&scenario, controller.as_mut(), args.quiet)?;
            let metrics = Metrics::of(&run);
            if args.json {
                crate::outln!("{}", metrics.to_json())?;
            } else {
                crate::out!("{}", metrics.summary())?;
            }
            run
        }
    };
    if let Some(dir) = &args.out {
        write_outputs(&[&run], dir, args.json)?;
    }
    Ok(())
}

/// Runs `hmpc simulate`.
pub fn run(args: Args) -> ExitCode {
    match execute(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hmpc simulate: {e}");
            ExitCode::FAILURE
        }
    }
}

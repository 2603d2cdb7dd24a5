//! `hmpc simulate`: one controller on a scenario, closed loop with the nonlinear plant.
//!
//! `hmpc simulate --controller wbc --scenario paper [--out DIR] [--json] [--quiet]` prints a
//! summary (or, with `--json`, one JSON object: `controller`, `max_abs_error`,
//! `accumulated_error_norm`, `accumulated_error_norm_by_task`, `hierarchy_held_fraction`,
//! `max_loop_residual`, `steps`) and with `--out` writes `DIR/<controller>.csv` and the figures.

use crate::metrics::Metrics;
use crate::plots::write_figures;
use crate::scenario::{run as run_scenario, Controller, Run, Scenario, WbcController};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// Controllers `--controller` accepts.
pub const CONTROLLERS: [&str; 2] = ["wbc", "mpc"];

/// Arguments of `hmpc simulate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Controller: wbc | mpc.
    #[arg(long, default_value = "wbc")]
    pub controller: String,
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
    /// MPC only: `closed-loop` (re-plan from the measured plant state) or `paper-open-loop`
    /// (re-plan from the QCQP's own prediction, as the paper's Algorithm 1).
    #[arg(long, default_value = "closed-loop")]
    pub mode: String,
    /// MPC only: write every QCQP of the run to DIR, one `hmpc qcqp solve` file per solve.
    #[arg(long, value_name = "DIR")]
    pub export_qcqp: Option<PathBuf>,
}

/// The controller called `name`, or an error saying which names exist.
pub fn make_controller(name: &str) -> Result<Box<dyn Controller>, String> {
    match name {
        "wbc" => Ok(Box::new(WbcController::new())),
        "mpc" => Ok(Box::new(crate::mpc_run::MpcController::new(
            hmpc_core::mpc::scorpio::paper_settings(),
            false,
            None,
        )?)),
        other => Err(format!(
            "unknown controller '{other}' (known: {})",
            CONTROLLERS.join(", ")
        )),
    }
}

/// Runs `controller` on `scenario` with a progress line on stderr once the run has taken more
/// than a second (unless `quiet`).
pub fn run_with_progress(
    scenario: &Scenario,
    controller: &mut dyn Controller,
    quiet: bool,
) -> Result<Run, String> {
    let start = Instant::now();
    let name = controller.name().to_string();
    let mut shown = false;
    let mut progress = |i: usize, n: usize| {
        if !quiet && start.elapsed().as_secs_f64() > 1.0 {
            eprint!(
                "\r[{name}] step {i}/{n} ({:.1} s)",
                start.elapsed().as_secs_f64()
            );
            let _ = std::io::stderr().flush();
            shown = true;
        }
    };
    let result = run_scenario(scenario, controller, &mut progress);
    if shown {
        eprintln!();
    }
    result
}

/// Writes `DIR/<controller>.csv`; returns its path.
pub fn write_csv(run: &Run, dir: &std::path::Path) -> Result<PathBuf, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let path = dir.join(format!("{}.csv", run.controller));
    std::fs::write(&path, run.to_csv()).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}

fn execute(args: &Args) -> Result<(), String> {
    if args.controller == "mpc" {
        return crate::cli::simulate_mpc::execute_with(
            &crate::cli::simulate_mpc::MpcSimulateOptions {
                scenario: args.scenario.clone(),
                mode: args.mode.clone(),
                out: args.out.clone(),
                json: args.json,
                quiet: args.quiet,
                export_qcqp: args.export_qcqp.clone(),
            },
        );
    }
    if args.mode != "closed-loop" || args.export_qcqp.is_some() {
        return Err("--mode and --export-qcqp apply to --controller mpc only".into());
    }
    let scenario = Scenario::by_name(&args.scenario)?;
    let mut controller = make_controller(&args.controller)?;
    let result = run_with_progress(&scenario, controller.as_mut(), args.quiet)?;
    let metrics = Metrics::of(&result);
    if args.json {
        println!("{}", metrics.to_json());
    } else {
        print!("{}", metrics.summary());
    }
    if let Some(dir) = &args.out {
        let csv = write_csv(&result, dir)?;
        let figures = write_figures(&[&result], dir);
        if !args.json {
            println!("wrote {}", csv.display());
        }
        match figures {
            Ok(files) => {
                if !args.json {
                    for f in files {
                        println!("wrote {}", f.display());
                    }
                }
            }
            Err(e) => return Err(format!("figures: {e}")),
        }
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

//! The MPC branch of `hmpc simulate --controller mpc`:
//! `--scenario paper [--mode closed-loop|paper-open-loop] [--out DIR] [--json] [--export-qcqp DIR]`.
//!
//! Same summary keys and files as the WBC run, plus `mode`, `solve_status_counts`,
//! `fallback_steps`, `solve_time_us` (median, max), `solver_iterations` (median, max),
//! `active_set_solves` (re-plans the active-set method solved without interior-point iterations),
//! `step_time_us` (linearise + condense + solve of a re-planning step) and `max_hierarchy_slack`.

use crate::cli::simulate::{run_with_progress, write_csv};
use crate::metrics::Metrics;
use crate::mpc_run::{run_open_loop, Mode, MpcController};
use crate::plots::write_figures;
use crate::scenario::{Run, Scenario};
use hmpc_core::mpc::scorpio;
use serde_json::Value;
use std::path::PathBuf;

/// What the MPC simulation needs from the command line.
#[derive(Clone, Debug)]
pub struct MpcSimulateOptions {
    /// Scenario name.
    pub scenario: String,
    /// `closed-loop` or `paper-open-loop`.
    pub mode: String,
    /// Output directory (CSV, figures).
    pub out: Option<PathBuf>,
    /// JSON output.
    pub json: bool,
    /// No progress line.
    pub quiet: bool,
    /// Directory for the QCQP files.
    pub export_qcqp: Option<PathBuf>,
}

/// Parses `--mode`.
pub fn parse_mode(mode: &str) -> Result<Mode, String> {
    match mode {
        "closed-loop" => Ok(Mode::ClosedLoop),
        "paper-open-loop" => Ok(Mode::PaperOpenLoop),
        other => Err(format!(
            "unknown --mode '{other}' (known: closed-loop, paper-open-loop)"
        )),
    }
}

/// Runs the MPC on `scenario` in `mode`; returns the run and the controller (statistics).
pub fn simulate_mpc(
    scenario: &Scenario,
    mode: Mode,
    check_against_clarabel: bool,
    export_qcqp: Option<PathBuf>,
    quiet: bool,
) -> Result<(Run, MpcController), String> {
    if let Some(dir) = &export_qcqp {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let mut mpc = MpcController::new(
        scorpio::paper_settings(),
        check_against_clarabel,
        export_qcqp,
    )?;
    let run = match mode {
        Mode::ClosedLoop => run_with_progress(scenario, &mut mpc, quiet)?,
        Mode::PaperOpenLoop => run_open_loop(scenario, &mut mpc)?,
    };
    if let Some(e) = &mpc.solver.export_error {
        return Err(format!("--export-qcqp: {e}"));
    }
    Ok((run, mpc))
}

/// The summary JSON of an MPC run: the shared metrics plus the MPC keys.
pub fn summary_json(run: &Run, mpc: &MpcController, mode: Mode) -> Value {
    let mut v = Metrics::of(run).to_json();
    if let (Value::Object(map), Value::Object(extra)) = (&mut v, mpc.stats_json()) {
        map.insert("mode".into(), Value::from(mode.name()));
        for (k, x) in extra {
            map.insert(k, x);
        }
    }
    v
}

/// Runs `hmpc simulate --controller mpc …`.
pub fn execute_with(opts: &MpcSimulateOptions) -> Result<(), String> {
    let scenario = Scenario::by_name(&opts.scenario)?;
    let mode = parse_mode(&opts.mode)?;
    let (run, mpc) = simulate_mpc(&scenario, mode, false, opts.export_qcqp.clone(), opts.quiet)?;
    let summary = summary_json(&run, &mpc, mode);
    if opts.json {
        println!("{summary}");
    } else {
        print!("{}", Metrics::of(&run).summary());
        println!("  mode = {}", mode.name());
        println!("  {}", mpc.stats_json());
        if let Some(dir) = &opts.export_qcqp {
            println!(
                "wrote {} QCQP files to {}",
                mpc.solver.exported,
                dir.display()
            );
        }
    }
    if let Some(dir) = &opts.out {
        let csv = write_csv(&run, dir)?;
        let files = write_figures(&[&run], dir).map_err(|e| format!("figures: {e}"))?;
        if !opts.json {
            println!("wrote {}", csv.display());
            for f in files {
                println!("wrote {}", f.display());
            }
        }
    }
    Ok(())
}

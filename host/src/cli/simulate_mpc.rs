//! The MPC run of `hmpc simulate --controller mpc` and `hmpc paper`: [`simulate_mpc`] runs it,
//! [`summary_json`] reports it with the WBC run's keys plus `mode`, `solve_status_counts`,
//! `fallback_steps`, `solve_time_us` (median, max), `solver_iterations` (median, max),
//! `active_set_solves` (re-plans the active-set method solved without interior-point iterations),
//! `step_time_us` (linearise + condense + solve of a re-planning step) and `max_hierarchy_slack`.

use crate::cli::runner::run_with_progress;
use crate::metrics::Metrics;
use crate::mpc_run::{run_open_loop, Mode, MpcController};
use crate::scenario::{Run, Scenario};
use hmpc_core::mpc::scorpio;
use serde_json::Value;
use std::path::PathBuf;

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

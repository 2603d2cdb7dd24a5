//! What every simulating subcommand shares: running a controller with a progress line, and
//! writing runs' CSVs and figures.

use crate::plots::write_figures;
use crate::run::{run as run_scenario, Controller, Run};
use crate::scenario::Scenario;
use hmpc_core::model::RobotModel;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Runs `controller` on `scenario` with a progress line on stderr once the run has taken more
/// than a second (unless `quiet`).
pub fn run_with_progress<R, const NQ: usize, const NA: usize, const NC: usize, const K: usize>(
    scenario: &Scenario<R, NQ, NA, NC, K>,
    controller: &mut dyn Controller<R, NQ, NA, NC, K>,
    quiet: bool,
) -> Result<Run, String>
where
    R: RobotModel<NQ, NA, NC> + Copy,
{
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

/// Checks before a run that `dir` exists or can be made and takes files (`--out`), so that a
/// long run does not end in a write error.
pub fn check_out_dir(dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("--out {}: {e}", dir.display()))?;
    let probe = dir.join(".hmpc-write-check");
    std::fs::write(&probe, b"").map_err(|e| format!("--out {}: {e}", dir.display()))?;
    std::fs::remove_file(&probe).map_err(|e| format!("--out {}: {e}", dir.display()))
}

/// Writes `DIR/<controller>.csv`; returns its path.
pub fn write_csv(run: &Run, dir: &Path) -> Result<PathBuf, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let path = dir.join(format!("{}.csv", run.controller));
    std::fs::write(&path, run.to_csv()).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}

/// Writes each run's CSV and the figures of all of them (overlaid) to `dir`, and names every
/// file written on stdout unless `quiet`.
pub fn write_outputs(runs: &[&Run], dir: &Path, quiet: bool) -> Result<(), String> {
    let mut written = Vec::with_capacity(runs.len());
    for run in runs {
        written.push(write_csv(run, dir)?);
    }
    written.extend(write_figures(runs, dir).map_err(|e| format!("figures: {e}"))?);
    if !quiet {
        for f in written {
            crate::outln!("wrote {}", f.display())?;
        }
    }
    Ok(())
}

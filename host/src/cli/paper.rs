//! `hmpc paper [--out DIR] [--json] [--check-against clarabel|none]`: the main job.
//!
//! Runs the hierarchical WBC and the MPC on the paper's §IV scenario, both in closed loop with
//! the nonlinear constrained plant, and prints them side by side with the paper's numbers:
//! max |error| per task axis, accumulated error norms and their ratio, hierarchy held
//! fraction. With `--check-against clarabel` (default) every QCQP of the MPC run is also
//! solved by Clarabel and the worst disagreement is reported. With `--out` the CSV series and
//! the Fig. 2–5 equivalents (both controllers on one set of axes) are written.
//!
//! `--json` prints `{"wbc": {..}, "mpc": {..}, "ratio_accumulated_error": ..,
//! "solver_agreement": {"max_objective_rel_diff": .., "max_x_diff": .., "problems": ..}}`.

use crate::cli::runner::{check_out_dir, write_outputs};
use crate::cli::simulate_mpc::summary_json;
use crate::metrics::Metrics;
use crate::mpc_run::{Mode, MpcStats};
use crate::robots::{simulate_paper, Job};
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;

/// The paper's §IV-C numbers.
pub mod reported {
    /// Max |error| of the wrist (x, y) under WBC, m.
    pub const WBC_WRIST: [f64; 2] = [0.0177, 0.0375];
    /// Max |error| of the wrist (x, y) under MPC, m.
    pub const MPC_WRIST: [f64; 2] = [0.0208, 0.0413];
    /// Max |error| of the elbow (x, z) under WBC, m.
    pub const WBC_ELBOW: [f64; 2] = [0.1310, 0.3033];
    /// Max |error| of the elbow (x, z) under MPC, m.
    pub const MPC_ELBOW: [f64; 2] = [0.0577, 0.3057];
    /// Accumulated error norm under WBC.
    pub const WBC_ACCUMULATED: f64 = 15.7235;
    /// Accumulated error norm under MPC.
    pub const MPC_ACCUMULATED: f64 = 11.5531;
}

/// Arguments of `hmpc paper`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Directory for the CSV time series and the figures (both controllers).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Also solve every QCQP of the MPC run with this reference solver: clarabel | none.
    #[arg(long, default_value = "clarabel")]
    pub check_against: String,
    /// No progress line.
    #[arg(long)]
    pub quiet: bool,
}

fn row(name: &str, ours: [f64; 2], paper: [f64; 2]) -> String {
    format!(
        "{name:<34} {:>10.4} {:>10.4} {:>12.4} {:>12.4}\n",
        ours[0], ours[1], paper[0], paper[1]
    )
}

/// The side-by-side table.
pub fn table(wbc: &Metrics, mpc: &Metrics) -> String {
    use reported::*;
    let mut s = format!(
        "{:<34} {:>10} {:>10} {:>12} {:>12}\n",
        "paper scenario (closed loop)", "WBC", "MPC", "paper WBC", "paper MPC"
    );
    s += &"-".repeat(82);
    s += "\n";
    let axes = |m: &Metrics, k: usize, a: usize| m.max_abs_error[k][a];
    s += &row(
        "wrist max |error| x (m)",
        [axes(wbc, 0, 0), axes(mpc, 0, 0)],
        [WBC_WRIST[0], MPC_WRIST[0]],
    );
    s += &row(
        "wrist max |error| y (m)",
        [axes(wbc, 0, 1), axes(mpc, 0, 1)],
        [WBC_WRIST[1], MPC_WRIST[1]],
    );
    s += &row(
        "elbow max |error| x (m)",
        [axes(wbc, 1, 0), axes(mpc, 1, 0)],
        [WBC_ELBOW[0], MPC_ELBOW[0]],
    );
    s += &row(
        "elbow max |error| z (m)",
        [axes(wbc, 1, 1), axes(mpc, 1, 1)],
        [WBC_ELBOW[1], MPC_ELBOW[1]],
    );
    s += &row(
        "accumulated error norm (m)",
        [wbc.accumulated_error_norm, mpc.accumulated_error_norm],
        [WBC_ACCUMULATED, MPC_ACCUMULATED],
    );
    s += &format!(
        "{:<34} {:>21.4} {:>25.4}\n",
        "ratio MPC / WBC",
        mpc.accumulated_error_norm / wbc.accumulated_error_norm,
        MPC_ACCUMULATED / WBC_ACCUMULATED
    );
    s += &format!(
        "{:<34} {:>10.3} {:>10.3} {:>25}\n",
        "hierarchy held (‖e_w‖ ≤ ‖e_e‖)",
        wbc.hierarchy_held_fraction,
        mpc.hierarchy_held_fraction,
        "all samples"
    );
    s += "accumulated error norm: Σ over the 81 control samples of ‖e_wrist‖ + ‖e_elbow‖ (the\n";
    s += "paper does not define its accumulation, so compare the ratio, not the absolute value).\n";
    s
}

fn execute(args: &Args) -> Result<(), String> {
    let check = match args.check_against.as_str() {
        "clarabel" => true,
        "none" => false,
        other => {
            return Err(format!(
                "unknown --check-against '{other}' (known: clarabel, none)"
            ))
        }
    };
    if let Some(dir) = &args.out {
        check_out_dir(dir)?;
    }
    let wbc_run = simulate_paper(&Job::Wbc, args.quiet)
        .map_err(|e| e.to_string())?
        .run;
    let job = Job::Mpc {
        mode: Mode::ClosedLoop,
        check,
        export: None,
    };
    let mpc_outcome = simulate_paper(&job, args.quiet).map_err(|e| e.to_string())?;
    let mpc_run = mpc_outcome.run;
    let mpc: MpcStats = mpc_outcome.mpc.unwrap_or_default();
    let wbc = Metrics::of(&wbc_run);
    let mpc_metrics = Metrics::of(&mpc_run);
    let ratio = mpc_metrics.accumulated_error_norm / wbc.accumulated_error_norm;
    if args.json {
        let mut agreement = mpc.solver.agreement.to_json();
        if !check {
            agreement = serde_json::Value::Null;
        }
        crate::outln!(
            "{}",
            json!({
                "wbc": wbc.to_json(),
                "mpc": summary_json(&mpc_run, &mpc, Mode::ClosedLoop),
                "ratio_accumulated_error": ratio,
                "solver_agreement": agreement,
            })
        )?;
    } else {
        crate::out!("{}", table(&wbc, &mpc_metrics))?;
        let stats = mpc.to_json();
        crate::outln!(
            "MPC: {} solves, status {}, fallback steps {}, solve time median {:.0} µs (max {:.0}), \
             iterations median {} (max {}), {} solved by the active-set method",
            stats["solves"],
            stats["solve_status_counts"],
            stats["fallback_steps"],
            stats["solve_time_us"]["median"].as_f64().unwrap_or(0.0),
            stats["solve_time_us"]["max"].as_f64().unwrap_or(0.0),
            stats["solver_iterations"]["median"],
            stats["solver_iterations"]["max"],
            stats["active_set_solves"],
        )?;
        if check {
            let a = &mpc.solver.agreement;
            crate::outln!(
                "solver agreement vs Clarabel over {} QCQPs: max objective rel. diff {:.2e}, max |x − x_ref| {:.2e}{}",
                a.problems,
                a.max_objective_rel_diff,
                a.max_x_diff,
                if a.clarabel_failures > 0 {
                    format!(" ({} not solved by Clarabel)", a.clarabel_failures)
                } else {
                    String::new()
                }
            )?;
        }
    }
    if let Some(dir) = &args.out {
        write_outputs(&[&wbc_run, &mpc_run], dir, args.json)?;
    }
    Ok(())
}

/// Runs `hmpc paper`.
pub fn run(args: Args) -> ExitCode {
    match execute(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hmpc paper: {e}");
            ExitCode::FAILURE
        }
    }
}

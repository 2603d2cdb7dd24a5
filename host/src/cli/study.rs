//! `hmpc study robustness --scenario FILE [--out DIR] [--json] [--seed N] [--threads N]
//! [--quiet] [--set KEY=VALUE]…`: the WBC and the MPC over the grid of the file's `[study]`
//! table (model–plant mismatch, measurement noise, torque limits; README "Robustness").
//! `hmpc study hierarchy --scenario FILE [--out DIR] [--json] [--set …]`: WBC, MPC and MPC
//! without its hierarchy constraints side by side (table, JSON with the MPC keys, overlaid
//! figures).
//!
//! Prints the one-factor tables (or, with `--json`, every point); with `--out` writes
//! `DIR/robustness.csv`, `DIR/robustness.json` and the figure `DIR/robustness.{png,svg}`. A
//! progress bar on stderr (unless `--quiet`); the points run on `--threads` threads (default: one
//! per core), with the same result for any number.

use crate::cli::runner::check_out_dir;
use crate::robots::SimulateError;
use crate::scenario::set;
use crate::study;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `hmpc study`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Subcommand, Debug)]
enum Command {
    /// WBC and MPC over model–plant mismatch, measurement noise and torque limits.
    Robustness(RobustnessArgs),
    /// The hierarchy's effect: WBC, MPC with its hierarchy constraints, MPC without them.
    Hierarchy(HierarchyArgs),
}

#[derive(clap::Args, Debug)]
struct HierarchyArgs {
    /// The scenario file.
    #[arg(long)]
    scenario: PathBuf,
    /// Override a key of the scenario file (as `hmpc simulate --set`).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Directory for the three runs' CSVs and the overlaid figures.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
}

/// WBC, MPC (hierarchy as in the file) and MPC with `mpc.hierarchy = "off"`.
fn hierarchy(args: &HierarchyArgs) -> Result<(), SimulateError> {
    use crate::cli::simulate_mpc::summary_json;
    use crate::mpc_run::Mode;
    use crate::robots::{simulate_file, Job};
    use crate::scenario::file::HierarchyName;
    let usage = SimulateError::Scenario;
    if let Some(dir) = &args.out {
        check_out_dir(dir).map_err(usage)?;
    }
    let file = set::load_file(&args.scenario, &args.set).map_err(usage)?;
    let mut off = file.clone();
    off.mpc.hierarchy = HierarchyName::Off;
    let mpc = Job::closed_loop_mpc();
    let wbc = simulate_file(&file, &Job::Wbc, true)?;
    let on = simulate_file(&file, &mpc, true)?;
    let mut without = simulate_file(&off, &mpc, true)?;
    without.run.controller = "mpc-hierarchy-off".into();
    let report = |o: &crate::robots::Outcome| match &o.mpc {
        Some(stats) => summary_json(&o.run, stats, Mode::ClosedLoop),
        None => crate::metrics::Metrics::of(&o.run).to_json(),
    };
    let runs = [&wbc, &on, &without];
    let run_error = SimulateError::Run;
    if args.json {
        let v = serde_json::json!({
            "wbc": report(&wbc),
            "mpc": report(&on),
            "mpc_hierarchy_off": report(&without),
        });
        crate::outln!("{v}").map_err(run_error)?;
    } else {
        let mut t = format!(
            "hierarchy of '{}': accumulated error norm by task (m), hierarchy held, plans whose \
             hierarchy constraints bind\n{:<20}",
            file.name, "controller"
        );
        for task in &file.tasks {
            t += &format!(" {:>12}", task.name);
        }
        t += &format!(
            " {:>10} {:>8} {:>9} {:>9}\n",
            "total", "held", "binding", "fallback"
        );
        for o in runs {
            let m = crate::metrics::Metrics::of(&o.run);
            t += &format!("{:<20}", o.run.controller);
            for v in &m.accumulated_error_norm_by_task {
                t += &format!(" {v:>12.4}");
            }
            let (binding, fallback) = match &o.mpc {
                Some(s) => (
                    format!(
                        "{}/{}",
                        s.solver.plans_with_active_hierarchy,
                        s.solver.times_us.len()
                    ),
                    s.fallback_steps.to_string(),
                ),
                None => ("—".into(), "—".into()),
            };
            t += &format!(
                " {:>10.4} {:>8.3} {binding:>9} {fallback:>9}\n",
                m.accumulated_error_norm, m.hierarchy_held_fraction
            );
        }
        crate::out!("{t}").map_err(run_error)?;
    }
    if let Some(dir) = &args.out {
        let records = [&wbc.run, &on.run, &without.run];
        crate::cli::runner::write_outputs(&records, dir, args.json).map_err(run_error)?;
    }
    Ok(())
}

#[derive(clap::Args, Debug)]
struct RobustnessArgs {
    /// The scenario file (its `[study]` table gives the grid).
    #[arg(long)]
    scenario: PathBuf,
    /// Override a key of the scenario file (as `hmpc simulate --set`), e.g. `study.payload=[0,3]`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Directory for the CSV, the JSON and the figure.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print every point as one JSON object instead of the tables.
    #[arg(long)]
    json: bool,
    /// Seed of the measurement noise (default: the file's `study.seed`).
    #[arg(long)]
    seed: Option<u64>,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

fn execute(args: &RobustnessArgs) -> Result<(), SimulateError> {
    let usage = SimulateError::Scenario;
    if let Some(dir) = &args.out {
        check_out_dir(dir).map_err(usage)?;
    }
    let file = set::load_file(&args.scenario, &args.set).map_err(usage)?;
    let points = study::grid(&file).map_err(usage)?.len();
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(points as u64).with_style(
            ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} points, {elapsed}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        )
    };
    bar.set_prefix(format!("{} robustness", file.name));
    let seed = args.seed.unwrap_or(file.study.seed);
    let result = study::run(&file, seed, args.threads, &|| bar.inc(1));
    bar.finish_and_clear();
    let study = result?;
    let run_error = SimulateError::Run;
    if args.json {
        crate::outln!("{}", study.to_json()).map_err(run_error)?;
    } else {
        crate::out!("{}", study.table()).map_err(run_error)?;
    }
    if let Some(dir) = &args.out {
        let write = |name: &str, text: String| {
            let p = dir.join(name);
            std::fs::write(&p, text)
                .map_err(|e| SimulateError::Run(format!("{}: {e}", p.display())))?;
            Ok::<PathBuf, SimulateError>(p)
        };
        let mut written = vec![
            write("robustness.csv", study.to_csv())?,
            write("robustness.json", study.to_json().to_string())?,
        ];
        written.extend(crate::plots::write_study_figure(&study, dir).map_err(run_error)?);
        if !args.json {
            for f in written {
                crate::outln!("wrote {}", f.display()).map_err(run_error)?;
            }
        }
    }
    Ok(())
}

/// Runs `hmpc study`.
pub fn run(args: Args) -> ExitCode {
    let result = match args.command {
        Command::Robustness(args) => execute(&args),
        Command::Hierarchy(args) => hierarchy(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(SimulateError::Scenario(e)) => {
            eprintln!("hmpc study: {e}");
            ExitCode::from(2)
        }
        Err(SimulateError::Run(e)) => {
            eprintln!("hmpc study: {e}");
            ExitCode::FAILURE
        }
    }
}

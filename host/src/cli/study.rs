//! `hmpc study robustness --scenario FILE [--out DIR] [--json] [--seed N] [--threads N]
//! [--quiet] [--set KEY=VALUE]…`: the WBC and the MPC over the grid of the file's `[study]`
//! table (model–plant mismatch, measurement noise, torque limits; README "Robustness").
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
    let path = args.scenario.display().to_string();
    let text = std::fs::read_to_string(&args.scenario)
        .map_err(|e| usage(format!("--scenario {path}: {e}")))?;
    let file = set::load(&text, &path, &args.set).map_err(usage)?;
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
    let Command::Robustness(args) = args.command;
    match execute(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(SimulateError::Scenario(e)) => {
            eprintln!("hmpc study robustness: {e}");
            ExitCode::from(2)
        }
        Err(SimulateError::Run(e)) => {
            eprintln!("hmpc study robustness: {e}");
            ExitCode::FAILURE
        }
    }
}

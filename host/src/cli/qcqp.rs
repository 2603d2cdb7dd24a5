//! `hmpc qcqp solve FILE.json [--solver hmpc|clarabel] [--precision f64|f32] [--json]`:
//! solve a QCQP from a file (format: README, "QCQP file format").

use crate::clarabel_ref::{reference_settings, solve_clarabel};
use crate::qcqp::{limits, QcqpProblem, QcqpResult};
use hmpc_core::qcqp::Settings;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `hmpc qcqp`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Subcommand, Debug)]
enum Command {
    /// Solve the QCQP in a JSON file.
    Solve(SolveArgs),
}

/// Which solver runs.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum Solver {
    Hmpc,
    Clarabel,
}

/// The hmpc solver's method (`--method`).
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum Method {
    /// The active-set method first, the interior point where it does not settle (the MPC's).
    Auto,
    /// The interior point (with the active-set polish of its solution unless `--polish off`).
    InteriorPoint,
    /// The active-set method alone (the interior point gets no iterations).
    ActiveSet,
}

/// On or off.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum Switch {
    On,
    Off,
}

/// Scalar precision of the hmpc solver.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum Precision {
    F64,
    F32,
}

#[derive(clap::Args, Debug)]
struct SolveArgs {
    /// The problem file.
    file: PathBuf,
    /// Solver to use.
    #[arg(long, value_enum, default_value = "hmpc")]
    solver: Solver,
    /// Precision of the hmpc solver (Clarabel always runs in f64).
    #[arg(long, value_enum, default_value = "f64")]
    precision: Precision,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
    /// Method of the hmpc solver (Clarabel's is its interior point); the default is the
    /// interior point with its active-set polish, `auto` is the MPC's.
    #[arg(long, value_enum, default_value = "interior-point")]
    method: Method,
    /// Most interior-point iterations (the solve's budget; with the size limits of the file
    /// format it bounds the time).
    #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u32).range(1..=1000))]
    max_iterations: u32,
    /// The active-set polish of an interior-point solution (`on`, the default: the exact
    /// minimiser of the final active set; `off`: the interior point's own µ-close point, as
    /// QOCO and Clarabel return theirs). Needs the core's `polish` feature, which the host
    /// build has. The hmpc solver's only: Clarabel has no polish.
    #[arg(long, value_enum, default_value = "on")]
    polish: Switch,
    /// Solve this many times and report the fastest solve (`solve_us`; a benchmark of the
    /// solve alone, the file read once).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    repeat: u32,
}

fn number(v: f64) -> serde_json::Value {
    serde_json::Number::from_f64(v).map_or(serde_json::Value::Null, serde_json::Value::Number)
}

/// The result and the fastest solve's wall time, µs.
fn solve(args: &SolveArgs) -> Result<(QcqpResult, f64), String> {
    let cannot = |e: std::io::Error| format!("cannot read {}: {e}", args.file.display());
    let bytes = std::fs::metadata(&args.file).map_err(cannot)?.len();
    if bytes > limits::FILE_BYTES {
        return Err(format!(
            "{}: {bytes} bytes, at most {} (README, \"QCQP file format\")",
            args.file.display(),
            limits::FILE_BYTES
        ));
    }
    let text = std::fs::read_to_string(&args.file).map_err(cannot)?;
    let problem = QcqpProblem::from_json(&text)?;
    let budget = args.max_iterations as usize;
    let polish = args.polish == Switch::On;
    let settings = |s: Settings<f64>| {
        match args.method {
            Method::Auto => s.with_active_set(true).with_max_iter(budget),
            Method::InteriorPoint => s.with_active_set(false).with_max_iter(budget),
            Method::ActiveSet => s.with_active_set(true).with_max_iter(0),
        }
        .with_polish(polish)
    };
    let settings32 = |s: Settings<f32>| {
        match args.method {
            Method::Auto => s.with_active_set(true).with_max_iter(budget),
            Method::InteriorPoint => s.with_active_set(false).with_max_iter(budget),
            Method::ActiveSet => s.with_active_set(true).with_max_iter(0),
        }
        .with_polish(polish)
    };
    let once = || match (args.solver, args.precision) {
        (Solver::Clarabel, _) => {
            let mut settings = reference_settings(1e-8);
            settings.max_iter = args.max_iterations;
            solve_clarabel(&problem, settings)
        }
        (Solver::Hmpc, Precision::F64) => problem
            .solve_hmpc::<f64>(&settings(Settings::default()))
            .map_err(|e| e.to_string()),
        (Solver::Hmpc, Precision::F32) => problem
            .solve_hmpc::<f32>(&settings32(Settings::default()))
            .map_err(|e| e.to_string()),
    };
    let mut best = f64::INFINITY;
    let mut result = None;
    for _ in 0..args.repeat {
        let start = std::time::Instant::now();
        let r = once()?;
        best = best.min(start.elapsed().as_secs_f64() * 1e6);
        result = Some(r);
    }
    result
        .map(|r| (r, best))
        .ok_or_else(|| "no solve".to_string())
}

/// The method that produced the result.
fn method_name(r: &QcqpResult) -> &'static str {
    if r.active_set {
        "active-set"
    } else {
        "interior-point"
    }
}

/// Runs `hmpc qcqp`.
pub fn run(args: Args) -> ExitCode {
    let Command::Solve(args) = args.command;
    let start = std::time::Instant::now();
    let solved = solve(&args);
    // Reading and parsing included: what a caller of the command waits for.
    let time_us = start.elapsed().as_secs_f64() * 1e6;
    match solved {
        Err(message) => {
            eprintln!("hmpc qcqp solve: {message}");
            ExitCode::from(2)
        }
        Ok((result, solve_us)) => {
            let printed = if args.json {
                let out = serde_json::json!({
                    "status": result.status.name(),
                    "x": result.x.iter().map(|v| number(*v)).collect::<Vec<_>>(),
                    "objective": number(result.objective),
                    "iterations": result.iterations,
                    "newton_steps": result.newton_steps,
                    "solver": result.solver,
                    "method": method_name(&result),
                    "time_us": time_us,
                    "solve_us": solve_us,
                });
                crate::outln!("{out}")
            } else {
                crate::out!(
                    "solver:     {}\nmethod:     {}\nstatus:     {}\nobjective:  {}\niterations: {}\nnewton:     {} steps of the working-set method\ntime:       {:.1} µs (reading and solving; the solve {:.1} µs)\nx:          {:?}\n",
                    result.solver,
                    method_name(&result),
                    result.status.name(),
                    result.objective,
                    result.iterations,
                    result.newton_steps,
                    time_us,
                    solve_us,
                    result.x
                )
            };
            if let Err(message) = printed {
                eprintln!("hmpc qcqp solve: {message}");
                return ExitCode::FAILURE;
            }
            if result.status.has_solution() {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            }
        }
    }
}

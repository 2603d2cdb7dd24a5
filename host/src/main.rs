//! The `hmpc` command line: each subcommand lives in `hmpc::cli::<name>`.
use clap::{Parser, Subcommand};
use hmpc::cli;
use std::process::ExitCode;

/// Hierarchical task-space MPC for underactuated, constrained robots.
#[derive(Parser)]
#[command(name = "hmpc", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run WBC and MPC on the paper's scenario and compare with the paper's numbers.
    Paper(cli::paper::Args),
    /// Simulate one controller on a scenario with the nonlinear constrained plant.
    Simulate(cli::simulate::Args),
    /// Print a robot model's dynamics, kinematics and constraints at a state.
    Model(cli::model::Args),
    /// Quadratically constrained quadratic programs.
    Qcqp(cli::qcqp::Args),
    /// Studies over many runs (robustness to mismatch, noise and limits).
    Study(cli::study::Args),
    /// Processor in the loop: the firmware's control loop under QEMU closed over the plant.
    Pil(cli::pil::Args),
}

fn main() -> ExitCode {
    match Cli::parse().command {
        Command::Paper(args) => cli::paper::run(args),
        Command::Simulate(args) => cli::simulate::run(args),
        Command::Model(args) => cli::model::run(args),
        Command::Qcqp(args) => cli::qcqp::run(args),
        Command::Study(args) => cli::study::run(args),
        Command::Pil(args) => cli::pil::run(args),
    }
}

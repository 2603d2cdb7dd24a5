//! The `hmpc` command line.
use clap::{Parser, Subcommand};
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
    /// Run the paper's scenario (WBC and MPC) and compare with the paper's numbers.
    Paper,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Paper => {
            eprintln!("hmpc paper: not yet implemented");
            ExitCode::FAILURE
        }
    }
}

//! `hmpc simulate`: Simulate a controller on a scenario.

use std::process::ExitCode;

/// Arguments of `hmpc simulate`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `hmpc simulate`.
pub fn run(_args: Args) -> ExitCode {
    eprintln!("hmpc simulate: not implemented yet");
    ExitCode::FAILURE
}

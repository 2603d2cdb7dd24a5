//! `hmpc model`: Print a robot model's dynamics at a state.

use std::process::ExitCode;

/// Arguments of `hmpc model`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `hmpc model`.
pub fn run(_args: Args) -> ExitCode {
    eprintln!("hmpc model: not implemented yet");
    ExitCode::FAILURE
}

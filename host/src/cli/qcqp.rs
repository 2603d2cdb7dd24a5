//! `hmpc qcqp`: Solve a QCQP from a JSON file.

use std::process::ExitCode;

/// Arguments of `hmpc qcqp`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `hmpc qcqp`.
pub fn run(_args: Args) -> ExitCode {
    eprintln!("hmpc qcqp: not implemented yet");
    ExitCode::FAILURE
}

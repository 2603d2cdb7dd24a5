//! `hmpc paper`: Run WBC and MPC on the paper's scenario and compare with the paper.

use std::process::ExitCode;

/// Arguments of `hmpc paper`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `hmpc paper`.
pub fn run(_args: Args) -> ExitCode {
    eprintln!("hmpc paper: not implemented yet");
    ExitCode::FAILURE
}

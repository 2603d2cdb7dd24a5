//! Subcommands of the `hmpc` binary, one module each.

pub mod model;
pub mod output;
pub mod paper;
pub mod pil;
pub mod qcqp;
pub mod runner;
pub mod simulate;
pub mod simulate_mpc;
pub mod study;

//! # hmpc (host)
//!
//! The front door on a PC: the `hmpc` command line, the nonlinear constrained plant simulator,
//! scenarios (the paper's built in, any other from a file), the robots and controller layouts of
//! the CLI, and the Clarabel reference adapter.
#![deny(missing_docs)]

pub mod clarabel_ref;
pub mod cli;
pub mod metrics;
pub mod mpc_run;
pub mod mpc_sparse;
pub mod pil;
pub mod plant;
pub mod plots;
pub mod qcqp;
pub mod robots;
pub mod run;
pub mod scenario;
pub mod study;
pub mod wbc_run;

//! # hmpc-core
//!
//! `no_std`, allocation-free hierarchical task-space model predictive control for
//! underactuated robots with closed kinematic chains (Lee et al., "MPC-Based Hierarchical
//! Task Space Control of Underactuated and Constrained Robots").
//!
//! The modules follow the paper's pipeline:
//! [`scalar`] and [`model`] (robot interface) → [`models`] (generated Scorpio dynamics).
#![no_std]
#![deny(missing_docs)]

pub mod constrained;
pub mod derivatives;
pub mod linearise;
pub mod model;
pub mod models;
pub mod mpc;
pub mod nominal;
pub mod qcqp;
pub mod real;
pub mod scalar;
pub mod spd;
pub mod task;
pub mod wbc;

/// The linear-algebra crate of every public type here (re-exported so that generated models
/// and user code name the same version).
pub use nalgebra;

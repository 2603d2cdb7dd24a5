//! # hmpc-core
//!
//! `no_std`, allocation-free hierarchical task-space model predictive control for
//! underactuated robots with closed kinematic chains (Lee et al., "MPC-Based Hierarchical
//! Task Space Control of Underactuated and Constrained Robots").
//!
//! ## A control loop
//!
//! The controller lives in a `static` (it holds tens of kilobytes of workspace, more than a
//! microcontroller's stack), is built there field by field with [`mpc::controller::Mpc::init_in`],
//! and is stepped once per control period with the measured state. [`Mpc::step`] re-plans every
//! `N_e` periods and otherwise plays the current plan; a plan that does not solve falls back to
//! the whole-body controller, reported in [`StepOutput::source`].
//!
//! ```
//! use core::mem::MaybeUninit;
//! use hmpc_core::models::ScorpioReduced;
//! use hmpc_core::mpc::controller::StepSource;
//! use hmpc_core::mpc::nominal_table::NominalTable;
//! use hmpc_core::mpc::scorpio::{self, ScorpioMpc10, ScorpioSolver10};
//! use hmpc_core::nalgebra::SVector;
//! use hmpc_core::nominal::{NominalGenerator, NominalSettings, NominalStage};
//!
//! // On a Cortex-M: `cortex_m::singleton!(: MaybeUninit<ScorpioMpc10<f32>> =
//! // MaybeUninit::uninit())` gives the `&'static mut` slot; a leaked box stands in for it here.
//! let slot: &'static mut MaybeUninit<ScorpioMpc10<f32>> = Box::leak(Box::new(MaybeUninit::uninit()));
//! let tasks = scorpio::paper_tasks::<f32>().unwrap();
//! let mpc = ScorpioMpc10::init_in(slot, scorpio::paper_settings(), tasks.clone());
//! let mut solver = ScorpioSolver10::<f32>::new(scorpio::solver_settings());
//!
//! // The nominal (inverse kinematics + WBC along the references), once before the loop:
//! // one stage per period the loop runs, plus a horizon.
//! const PERIODS: usize = 6;
//! let trajectory = scorpio::paper_trajectory();
//! let q0 = SVector::from(ScorpioReduced::PAPER_INITIAL.map(|v| v as f32));
//! let mut stages = vec![NominalStage::zeros(); PERIODS + 10 + 1];
//! let settings = NominalSettings::with_period(0.01);
//! NominalGenerator::new(q0, SVector::zeros())
//!     .fill_window(&scorpio::MODEL, &tasks, &trajectory, &settings, 0, &mut stages)
//!     .unwrap();
//! let nominal = NominalTable { stages: &stages, tasks: &tasks, trajectory: &trajectory, t0: 0.0, dt: 0.01 };
//!
//! // The control task, once per period: measured state [q; q̇] in, torque out.
//! let mut state = SVector::<f32, 16>::zeros();
//! state.fixed_rows_mut::<8>(0).copy_from(&q0);
//! for k in 0..PERIODS {
//!     let out = mpc.step(&scorpio::MODEL, &nominal, &mut solver, k, &state).unwrap();
//!     assert_ne!(out.source, StepSource::Fallback);
//!     let _torque: &SVector<f32, 4> = &out.torque; // to the drives
//!     // ... and `state` from the encoders at the next period (here it stays).
//! }
//! ```
//!
//! ## The pipeline
//!
//! The modules follow the paper: [`scalar`] and [`model`] (robot interface) → [`models`]
//! (generated dynamics: Scorpio, the Panda) → [`task`] and [`waypoints`] (what to track) → [`constrained`] (loop closures, (1)–(5)) →
//! [`wbc`] (the hierarchical whole-body controller, (6)–(12)) → [`nominal`] (IK/ID nominal,
//! (34)–(35)) → [`linearise`] ((17)–(20)) → [`mpc::condense`] (the horizon QCQP, (21)–(33)) →
//! [`qcqp`] (the interior-point / active-set solver) → [`mpc::controller`] (Algorithm 1).
//!
//! ## Features
//!
//! | feature | default | what it does |
//! | --- | --- | --- |
//! | `polish` | yes | the active-set polish after an interior-point solve ([`qcqp::Settings::polish`]); implies `active-set` |
//! | `active-set` | via `polish` | the QCQP solver's active-set method before the interior point ([`qcqp::Settings::active_set`], which the MPC uses); without it the setting is ignored |
//! | `compact-duals` | no | dual-number arithmetic out of line instead of inlined N-lane loops: the MPC firmware's `.text` 861 KB → 321 KB on a Cortex-M4F for ~5 % more linearisation instructions |
//! | `defmt` | no | `defmt::Format` for the status and error enums (firmware logging) |
//!
//! A firmware build takes `default-features = false, features = ["active-set",
//! "compact-duals"]` (see `firmware-example/Cargo.toml`).
//!
//! [`Mpc::step`]: mpc::controller::Mpc::step
//! [`StepOutput::source`]: mpc::controller::StepOutput::source
#![no_std]
#![deny(missing_docs)]
// Lint policy (docs/testing.md, "No panics in the core"): no explicit or implicit panic by
// `unwrap`, `expect`, `panic!`, `unreachable!`, `todo!` or `unimplemented!` outside tests.
// Indexing (`m[(r, c)]`, `v[j]`) stays: it is the linear algebra's notation, every index is a
// loop bound of a const dimension, and the property tests run the core on adversarial data.
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::unreachable,
        clippy::todo,
        clippy::unimplemented
    )
)]

pub mod constrained;
pub mod derivatives;
pub mod linearise;
pub mod link;
pub mod model;
pub mod models;
pub mod mpc;
pub mod nominal;
pub mod qcqp;
pub mod real;
pub mod safety;
pub mod scalar;
pub mod spd;
pub mod task;
pub mod waypoints;
pub mod wbc;

/// The linear-algebra crate of every public type here (re-exported so that generated models
/// and user code name the same version).
pub use nalgebra;

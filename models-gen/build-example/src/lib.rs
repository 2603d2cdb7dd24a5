//! A crate that brings its own robots to hmpc: `build.rs` runs `hmpc-models-gen` on each
//! side file in `robot/`, and the generated modules are included here. The types implement
//! [`hmpc_core::model::RobotModel`], so every algorithm of `hmpc-core` runs on them.
//!
//! - [`cart_pole::CartPole`]: a cart on a rail (prismatic joint) carrying a pole (revolute),
//!   the toy whose dynamics have a closed form (`tests/closed_form.rs`).
//! - [`gripper::Gripper`]: a wrist and two prismatic fingers coupled by a URDF `<mimic>`,
//!   which becomes a constraint row (`tests/mimic.rs`).
//!
//! ```
//! use hmpc_build_example::cart_pole::CartPole;
//! use hmpc_core::model::RobotModel;
//! use hmpc_core::nalgebra::{SMatrix, SVector};
//!
//! let q = SVector::<f64, 2>::from(CartPole::UPRIGHT);
//! let mut mass = SMatrix::<f64, 2, 2>::zeros();
//! CartPole.mass_matrix(&q, &mut mass);
//! assert!((mass[(0, 0)] - 2.5).abs() < 1e-12); // cart + pole
//! ```
#![no_std]

/// The cart-pole, generated from `robot/cart-pole.toml`.
pub mod cart_pole {
    include!(concat!(env!("OUT_DIR"), "/cart_pole.rs"));
}

/// The mimic-coupled gripper, generated from `robot/gripper.toml`.
pub mod gripper {
    include!(concat!(env!("OUT_DIR"), "/gripper.rs"));
}

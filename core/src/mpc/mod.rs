//! Hierarchical task-space MPC (paper §III, Algorithm 1).
//!
//! - [`stage`]: one horizon stage from a [`crate::linearise::StageLinearisation`], with the
//!   constraint force kept as a variable (paper form) or eliminated through the loop closure;
//! - [`condense`]: the dense QCQP in the stacked input deviations, with the convexified
//!   hierarchy constraints.

pub mod condense;
pub mod stage;
pub mod tasks;

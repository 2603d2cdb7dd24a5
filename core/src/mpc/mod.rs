//! Hierarchical task-space MPC (paper §III, Algorithm 1).
//!
//! - [`stage`]: one horizon stage from a [`crate::linearise::StageLinearisation`], with the
//!   constraint force kept as a variable (paper form) or eliminated through the loop closure;
//! - [`condense`]: the dense QCQP in the stacked input deviations, with the convexified
//!   hierarchy constraints;
//! - [`solver`]: the QCQP back-end trait and its implementation with [`crate::qcqp`];
//! - [`controller`]: the receding-horizon controller and its step API;
//! - [`realtime`]: the controller split into a control task and a preemptible re-plan, for
//!   a real-time loop;
//! - [`layout`]: every size of a controller from the robot, horizon and tasks
//!   ([`crate::mpc_types!`]);
//! - [`tasks`]: stacking the rows of a [`crate::task::TaskSet`];
//! - [`nominal_table`]: the nominal source over precomputed stages;
//! - [`scorpio`]: sizes, aliases and the paper's settings for Scorpio (reduced).

pub mod condense;
pub mod controller;
pub mod layout;
pub mod nominal_table;
pub mod realtime;
pub mod scorpio;
pub mod solver;
pub mod stage;
pub mod tasks;

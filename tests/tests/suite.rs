//! The integration tests of hmpc-tests as one test binary: each file of this directory is a
//! module here, so the generic code they share (the models with dual numbers, the MPC, the
//! solver) is compiled once instead of once per file (`docs/testing.md`). Run one family with
//! `cargo test -p hmpc-tests --test suite model_`.

/// Helpers shared by several modules.
#[path = "common/mod.rs"]
mod common;

#[path = "constrained_dynamics.rs"]
mod constrained_dynamics;
#[path = "link_protocol.rs"]
mod link_protocol;
#[path = "model_closed_form.rs"]
mod model_closed_form;
#[path = "model_derivatives.rs"]
mod model_derivatives;
#[path = "model_lagrange.rs"]
mod model_lagrange;
#[path = "model_mass_matrix.rs"]
mod model_mass_matrix;
#[path = "model_panda.rs"]
mod model_panda;
#[path = "model_paper_initial.rs"]
mod model_paper_initial;
#[path = "mpc_condense_reuse.rs"]
mod mpc_condense_reuse;
#[path = "mpc_f32_run.rs"]
mod mpc_f32_run;
#[path = "mpc_hierarchy_binding.rs"]
mod mpc_hierarchy_binding;
#[path = "mpc_horizon_data.rs"]
mod mpc_horizon_data;
#[path = "mpc_init_in.rs"]
mod mpc_init_in;
#[path = "mpc_layout.rs"]
mod mpc_layout;
#[path = "mpc_limits_and_warm_start.rs"]
mod mpc_limits_and_warm_start;
#[path = "mpc_linearise.rs"]
mod mpc_linearise;
#[path = "mpc_panda_linearise.rs"]
mod mpc_panda_linearise;
#[path = "mpc_paper.rs"]
mod mpc_paper;
#[path = "mpc_qcqp.rs"]
mod mpc_qcqp;
#[path = "mpc_realtime.rs"]
mod mpc_realtime;
#[path = "mpc_sparse.rs"]
mod mpc_sparse;
#[path = "mpc_stage.rs"]
mod mpc_stage;
#[path = "mpc_warm_start_after_failure.rs"]
mod mpc_warm_start_after_failure;
#[path = "plant_energy.rs"]
mod plant_energy;
#[path = "plant_scorpio_energy.rs"]
mod plant_scorpio_energy;
#[path = "qcqp_active_set.rs"]
mod qcqp_active_set;
#[path = "qcqp_agreement.rs"]
mod qcqp_agreement;
#[path = "qcqp_polish.rs"]
mod qcqp_polish;
#[path = "qcqp_special.rs"]
mod qcqp_special;
#[path = "safety_bad_samples.rs"]
mod safety_bad_samples;
#[path = "safety_faults.rs"]
mod safety_faults;
#[path = "safety_properties.rs"]
mod safety_properties;
#[path = "scenario_files.rs"]
mod scenario_files;
#[path = "study_robustness.rs"]
mod study_robustness;
#[path = "task_waypoints.rs"]
mod task_waypoints;
#[path = "wbc_hierarchy.rs"]
mod wbc_hierarchy;
#[path = "wbc_joint_damping.rs"]
mod wbc_joint_damping;
#[path = "wbc_nominal.rs"]
mod wbc_nominal;
#[path = "wbc_paper_scenario.rs"]
mod wbc_paper_scenario;
#[path = "wbc_refusals.rs"]
mod wbc_refusals;
#[path = "wbc_scorpio_precision.rs"]
mod wbc_scorpio_precision;
#[path = "wbc_simulate_outputs.rs"]
mod wbc_simulate_outputs;

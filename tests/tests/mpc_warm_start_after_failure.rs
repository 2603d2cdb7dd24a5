//! After a plan whose solve did not end `solved`, the next plan's warm start (and hierarchy
//! linearisation point) is the last *solved* solution shifted by the samples since *its*
//! start, not since the failed plan's: a failed plan moves the plan's start but keeps the old
//! solution, and shifting that solution by only `N_e` misaligns it by the failed plans' count.

use hmpc::mpc_run::nominal_stages;
use hmpc::scenario::Scenario;
use hmpc_core::mpc::scorpio::{self, np10, ScorpioMpc10};
use hmpc_core::qcqp::Status;

use crate::common::{nominal_state, FailOnce};

#[test]
fn the_warm_start_after_a_failed_plan_is_the_last_solved_one_shifted_from_its_start() {
    let scenario = Scenario::paper();
    let stages = nominal_stages(&scenario, scenario.horizon).unwrap();
    let table = scenario.nominal_table(&stages);
    let ne = scorpio::paper_settings::<f64, 4>().execution_steps;
    let mut mpc = Box::new(ScorpioMpc10::new(
        scorpio::paper_settings(),
        scorpio::paper_tasks().unwrap(),
    ));
    let mut solver = FailOnce::new(1);
    let x = |i: usize| nominal_state(&stages, i);
    // Plan at 0 solves, the one at N_e "fails", then the one at 2 N_e is built.
    mpc.plan(&scenario.model, &table, &mut solver, 0, &x(0))
        .unwrap();
    let solved = mpc.solution;
    let failed = mpc
        .plan(&scenario.model, &table, &mut solver, ne, &x(ne))
        .unwrap();
    assert_eq!(failed.status, Status::MaxIterations);
    assert_eq!(mpc.solution, solved, "a failed plan keeps the solution");
    mpc.build(&scenario.model, &table, 2 * ne, &x(2 * ne))
        .unwrap();
    let warm = mpc.linearisation_point();
    let nv = np10::NV;
    for i in 0..np10::NP {
        // Stage i of the new plan is stage i + 2 N_e of the solved one (its last past the end).
        let from = (i + 2 * ne).min(np10::NP - 1);
        for c in 0..nv {
            assert_eq!(
                warm[i * nv + c],
                solved[from * nv + c],
                "stage {i} input {c}"
            );
        }
    }
}

/// A prediction from a measured state needs a solved plan that covers the sample: after the
/// plan at `N_e` failed it is `None` (the plan's stages are built, its inputs are not a
/// solution), as it is for a sample before the plan's start; the solved plan before it
/// predicted from every sample it covers.
#[test]
fn no_prediction_without_a_solved_plan_covering_the_sample() {
    let scenario = Scenario::paper();
    let stages = nominal_stages(&scenario, scenario.horizon).unwrap();
    let table = scenario.nominal_table(&stages);
    let ne = scorpio::paper_settings::<f64, 4>().execution_steps;
    let mut mpc = Box::new(ScorpioMpc10::new(
        scorpio::paper_settings(),
        scorpio::paper_tasks().unwrap(),
    ));
    let mut solver = FailOnce::new(1);
    let x = |i: usize| nominal_state(&stages, i);
    mpc.plan(&scenario.model, &table, &mut solver, ne, &x(ne))
        .unwrap();
    assert!(mpc.predicted_state_from(ne, &x(ne), 2).is_some());
    assert!(mpc.predicted_state_from(ne + 1, &x(ne + 1), 2).is_some());
    assert!(mpc.predicted_state_from(ne - 1, &x(ne - 1), 2).is_none());
    let failed = mpc
        .plan(&scenario.model, &table, &mut solver, 2 * ne, &x(2 * ne))
        .unwrap();
    assert_eq!(failed.status, Status::MaxIterations);
    assert!(mpc.predicted_state_from(2 * ne, &x(2 * ne), 2).is_none());
    assert!(mpc
        .predicted_state_from(2 * ne + 1, &x(2 * ne + 1), 2)
        .is_none());
}

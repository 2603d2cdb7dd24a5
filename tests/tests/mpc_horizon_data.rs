//! What the controller hands on besides the plan: the nominal joint velocities of its
//! horizon (the velocity limits' reference) and the WBC fallback's torque, which must be the
//! WBC's at the measured state and the nominal's task references.

use hmpc_core::mpc::controller::{Mpc, StepSource};
use hmpc_core::mpc::scorpio::{self, NQ};
use hmpc_core::task::{TaskReference, TaskTrajectory};
use hmpc_core::wbc::Wbc;
use nalgebra::SVector;

use crate::common::{nominal_state, PaperNominal};

/// After plans at 0 and 3 (the second keeps 7 stages and linearises 3), the horizon's nominal
/// velocities are the nominal's `q̇^d` at the states `1 … N_p` of the plan.
#[test]
fn the_horizons_nominal_velocities_are_the_nominals() {
    let nominal = PaperNominal::<f64>::new(40);
    let (stages, table) = (&nominal.stages, nominal.table());
    let mut mpc: Box<scorpio::ScorpioMpc10<f64>> =
        Box::new(Mpc::new(scorpio::paper_settings(), nominal.tasks.clone()));
    let mut solver = Box::new(scorpio::ScorpioSolver10::<f64>::new(
        scorpio::solver_settings(),
    ));
    for index in [0, 3] {
        let x = nominal_state(stages, index);
        mpc.plan(&scorpio::MODEL, &table, solver.as_mut(), index, &x)
            .unwrap();
        for i in 0..10 {
            assert_eq!(
                mpc.horizon().nominal_velocity[i],
                stages[index + i + 1].qd,
                "plan at {index}, state {}",
                i + 1
            );
        }
    }
}

/// A plan that does not solve (the solver given no iterations) leaves the sample to the WBC:
/// its torque is the WBC's own at the measured `(q, q̇)` with the trajectory's references.
#[test]
fn the_fallback_is_the_wbc_at_the_measured_state() {
    let nominal = PaperNominal::<f64>::new(40);
    let (stages, table, tasks) = (&nominal.stages, nominal.table(), &nominal.tasks);
    let settings = scorpio::paper_settings::<f64, { scorpio::NA }>();
    let mut mpc: Box<scorpio::ScorpioMpc10<f64>> = Box::new(Mpc::new(settings, tasks.clone()));
    let mut solver = Box::new(scorpio::ScorpioSolver10::<f64>::new(
        scorpio::solver_settings::<f64>()
            .with_active_set(false)
            .with_max_iter(0),
    ));
    let index = 12;
    // A moving, off-nominal state: q̇ distinct per joint, so a mixed-up q̇ shows.
    let mut x = nominal_state(stages, index);
    for j in 0..NQ {
        x[NQ + j] = stages[index].qd[j] + 0.01 * (j as f64 + 1.0);
    }
    let out = mpc
        .step(&scorpio::MODEL, &table, solver.as_mut(), index, &x)
        .unwrap();
    assert_eq!(out.source, StepSource::Fallback);
    let t = index as f64 * scorpio::DT;
    let refs: Vec<TaskReference<f64>> = (0..2)
        .map(|k| nominal.trajectory.reference(k, t).unwrap())
        .collect();
    let q = SVector::<f64, NQ>::from_fn(|j, _| x[j]);
    let qd = SVector::<f64, NQ>::from_fn(|j, _| x[NQ + j]);
    let mut wbc = Box::new(Wbc::<f64, 8, 4, 4, 2>::new());
    let expected = *wbc
        .compute(&scorpio::MODEL, tasks, &refs, &q, &qd, &settings.wbc)
        .unwrap();
    let error = (out.torque - expected).amax();
    assert!(
        error <= 1e-12 * (1.0 + expected.amax()),
        "fallback {} vs WBC {expected}: {error:e}",
        out.torque
    );
}

/// A nominal table read as a source of the wrong sizes answers "no point" (the controller then
/// refuses the plan by name) instead of filling part of the point: a state size that is not
/// `2 NQ`, or an input size that is not `NA + NC`, each on its own.
#[test]
fn a_nominal_table_of_the_wrong_sizes_gives_no_point() {
    use hmpc_core::mpc::controller::{NominalPoint, NominalSource};
    let nominal = PaperNominal::<f64>::new(3);
    let table = nominal.table();
    let mut right = NominalPoint::<f64, 16, 8, 4>::zeros();
    assert!(NominalSource::<f64, 16, 8, 4>::point(&table, 1, &mut right));
    assert_eq!(right.state, nominal_state(&nominal.stages, 1));
    let mut long_state = NominalPoint::<f64, 17, 8, 4>::zeros();
    assert!(!NominalSource::<f64, 17, 8, 4>::point(
        &table,
        1,
        &mut long_state
    ));
    let mut long_input = NominalPoint::<f64, 16, 9, 4>::zeros();
    assert!(!NominalSource::<f64, 16, 9, 4>::point(
        &table,
        1,
        &mut long_input
    ));
    // Past the table's last stage there is no point either.
    assert!(!NominalSource::<f64, 16, 8, 4>::point(
        &table, 3, &mut right
    ));
}

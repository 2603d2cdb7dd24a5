//! What the controller hands on besides the plan: the nominal joint velocities of its
//! horizon (the velocity limits' reference) and the WBC fallback's torque, which must be the
//! WBC's at the measured state and the nominal's task references.

use hmpc_core::mpc::controller::{Mpc, StepSource};
use hmpc_core::mpc::nominal_table::NominalTable;
use hmpc_core::mpc::scorpio::{self, NQ};
use hmpc_core::nominal::{NominalGenerator, NominalSettings, NominalStage};
use hmpc_core::task::{TaskReference, TaskTrajectory};
use hmpc_core::wbc::Wbc;
use nalgebra::SVector;

type Stage = NominalStage<f64, 8, 4, 4, 2>;

fn paper_nominal(steps: usize) -> Vec<Stage> {
    let q0 = SVector::from(hmpc_core::models::ScorpioReduced::PAPER_INITIAL);
    let mut generator = NominalGenerator::<f64, 8, 4, 4, 2>::new(q0, SVector::zeros());
    let mut stages = vec![Stage::zeros(); steps];
    generator
        .fill_window(
            &scorpio::MODEL,
            &scorpio::paper_tasks().unwrap(),
            &scorpio::paper_trajectory(),
            &NominalSettings::with_period(scorpio::DT),
            0,
            &mut stages,
        )
        .unwrap();
    stages
}

/// After plans at 0 and 3 (the second keeps 7 stages and linearises 3), the horizon's nominal
/// velocities are the nominal's `q̇^d` at the states `1 … N_p` of the plan.
#[test]
fn the_horizons_nominal_velocities_are_the_nominals() {
    let stages = paper_nominal(40);
    let (tasks, trajectory) = (scorpio::paper_tasks().unwrap(), scorpio::paper_trajectory());
    let table = NominalTable {
        stages: &stages,
        tasks: &tasks,
        trajectory: &trajectory,
        t0: 0.0,
        dt: scorpio::DT,
    };
    let mut mpc: Box<scorpio::ScorpioMpc10<f64>> =
        Box::new(Mpc::new(scorpio::paper_settings(), tasks.clone()));
    let mut solver = Box::new(scorpio::ScorpioSolver10::<f64>::new(
        scorpio::solver_settings(),
    ));
    for index in [0, 3] {
        let mut x = SVector::<f64, 16>::zeros();
        x.fixed_rows_mut::<8>(0).copy_from(&stages[index].q);
        x.fixed_rows_mut::<8>(8).copy_from(&stages[index].qd);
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
    let stages = paper_nominal(40);
    let (tasks, trajectory) = (scorpio::paper_tasks().unwrap(), scorpio::paper_trajectory());
    let table = NominalTable {
        stages: &stages,
        tasks: &tasks,
        trajectory: &trajectory,
        t0: 0.0,
        dt: scorpio::DT,
    };
    let settings = scorpio::paper_settings::<f64, { scorpio::NA }>();
    let mut mpc: Box<scorpio::ScorpioMpc10<f64>> = Box::new(Mpc::new(settings, tasks.clone()));
    let mut solver = Box::new(scorpio::ScorpioSolver10::<f64>::new(
        scorpio::solver_settings::<f64>()
            .with_active_set(false)
            .with_max_iter(0),
    ));
    let index = 12;
    // A moving, off-nominal state: q̇ distinct per joint, so a mixed-up q̇ shows.
    let mut x = SVector::<f64, 16>::zeros();
    x.fixed_rows_mut::<8>(0).copy_from(&stages[index].q);
    for j in 0..NQ {
        x[NQ + j] = stages[index].qd[j] + 0.01 * (j as f64 + 1.0);
    }
    let out = mpc
        .step(&scorpio::MODEL, &table, solver.as_mut(), index, &x)
        .unwrap();
    assert_eq!(out.source, StepSource::Fallback);
    let t = index as f64 * scorpio::DT;
    let refs: Vec<TaskReference<f64>> = (0..2)
        .map(|k| trajectory.reference(k, t).unwrap())
        .collect();
    let q = SVector::<f64, NQ>::from_fn(|j, _| x[j]);
    let qd = SVector::<f64, NQ>::from_fn(|j, _| x[NQ + j]);
    let mut wbc = Box::new(Wbc::<f64, 8, 4, 4, 2>::new());
    let expected = *wbc
        .compute(&scorpio::MODEL, &tasks, &refs, &q, &qd, &settings.wbc)
        .unwrap();
    let error = (out.torque - expected).amax();
    assert!(
        error <= 1e-12 * (1.0 + expected.amax()),
        "fallback {} vs WBC {expected}: {error:e}",
        out.torque
    );
}

//! The f32 MPC along the paper run, as the Cortex-M4F firmware runs it: nominal generated in
//! f32 from the paper's initial state, the recorded states of the host's closed-loop run
//! (`firmware-example/data/mpc_states.rs`), a step every sample. Every re-plan must end
//! `solved` (the firmware's CI gate), checked here on the host first.

use hmpc_core::models::ScorpioReduced;
use hmpc_core::mpc::controller::StepSource;
use hmpc_core::mpc::nominal_table::NominalTable;
use hmpc_core::mpc::scorpio::{self, ScorpioMpc10, ScorpioSolver10};
use hmpc_core::nominal::{NominalGenerator, NominalSettings, NominalStage};
use hmpc_core::qcqp::Status;
use nalgebra::SVector;

#[allow(dead_code)] // the recording also names its source, unused here
mod recorded {
    include!("../../firmware-example/data/mpc_states.rs");
}

#[test]
fn f32_replans_along_the_paper_run_all_solve() {
    let tasks = scorpio::paper_tasks::<f32>().unwrap();
    let trajectory = scorpio::paper_trajectory::<f32>();
    let q0 = SVector::<f32, 8>::from_fn(|j, _| ScorpioReduced::PAPER_INITIAL[j] as f32);
    let mut generator = NominalGenerator::<f32, 8, 4, 4, 2>::new(q0, SVector::zeros());
    let steps = recorded::STATES.len();
    let mut stages = vec![NominalStage::zeros(); steps + 11];
    generator
        .fill_window(
            &scorpio::MODEL,
            &tasks,
            &trajectory,
            &NominalSettings::with_period(scorpio::DT as f32),
            0,
            &mut stages,
        )
        .unwrap();
    let table = NominalTable {
        stages: &stages,
        tasks: &tasks,
        trajectory: &trajectory,
        t0: 0.0f32,
        dt: scorpio::DT as f32,
    };
    let mut mpc = Box::new(ScorpioMpc10::<f32>::new(
        scorpio::paper_settings(),
        tasks.clone(),
    ));
    let mut solver = Box::new(ScorpioSolver10::<f32>::new(scorpio::solver_settings()));
    let mut report = Vec::new();
    for (k, x) in recorded::STATES.iter().enumerate() {
        let state = SVector::<f32, 16>::from_fn(|j, _| x[j] as f32);
        let out = mpc
            .step(&scorpio::MODEL, &table, solver.as_mut(), k, &state)
            .unwrap();
        if let Some(s) = out.solve {
            report.push((k, s.status, s.iterations));
        }
        assert_ne!(out.source, StepSource::Fallback, "step {k}: {report:?}");
    }
    println!("f32 re-plans (step, status, iterations): {report:?}");
    assert_eq!(report.len(), 27);
    assert!(report.iter().all(|r| r.1 == Status::Solved), "{report:?}");
    // Iterations stay few (each costs ≈ 0.6 M instructions on the M4F).
    assert!(report.iter().all(|r| r.2 <= 10), "{report:?}");
}

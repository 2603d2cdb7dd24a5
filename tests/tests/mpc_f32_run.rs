//! The f32 MPC along the paper run, as the Cortex-M4F firmware runs it: the f64 nominal
//! rounded to f32 (what `firmware-example/build.rs` ships), the recorded states of the host's
//! closed-loop run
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
    let q0 = SVector::<f64, 8>::from(ScorpioReduced::PAPER_INITIAL);
    let mut generator = NominalGenerator::<f64, 8, 4, 4, 2>::new(q0, SVector::zeros());
    let steps = recorded::STATES.len();
    let mut nominal = vec![NominalStage::zeros(); steps + 11];
    generator
        .fill_window(
            &scorpio::MODEL,
            &scorpio::paper_tasks::<f64>().unwrap(),
            &scorpio::paper_trajectory::<f64>(),
            &NominalSettings::with_period(scorpio::DT),
            0,
            &mut nominal,
        )
        .unwrap();
    // What the MPC reads of a stage, rounded to f32 as the firmware's table is.
    let stages: Vec<NominalStage<f32, 8, 4, 4, 2>> = nominal
        .iter()
        .map(|s| {
            let mut o = NominalStage::zeros();
            o.index = s.index;
            o.q = s.q.map(|v| v as f32);
            o.qd = s.qd.map(|v| v as f32);
            o.gamma = s.gamma.map(|v| v as f32);
            o.constraint_force = s.constraint_force.map(|v| v as f32);
            o
        })
        .collect();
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
    let reference: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string("../firmware-example/data/host-reference.json").unwrap(),
    )
    .unwrap();
    let host: Vec<Vec<f64>> = serde_json::from_value(reference["torques"].clone()).unwrap();
    let mut worst_before_singularity = 0.0f64;
    let mut report = Vec::new();
    for (k, x) in recorded::STATES.iter().enumerate() {
        let state = SVector::<f32, 16>::from_fn(|j, _| x[j] as f32);
        let out = mpc
            .step(&scorpio::MODEL, &table, solver.as_mut(), k, &state)
            .unwrap();
        if let Some(s) = out.solve {
            report.push((k, s.status, s.iterations));
        }
        // Before the elbow's singularity the f32 torques are the host's f64 ones to 1e-4;
        // after it the plans' flat direction (input Hessian condition up to 2.6e6) is beyond
        // f32 (README.md of the firmware, "f32 and the host").
        if k < 68 {
            let scale = host[k].iter().fold(1e-3f64, |m, v| m.max(v.abs()));
            let diff = (0..4).fold(0.0f64, |m, j| {
                m.max((f64::from(out.torque[j]) - host[k][j]).abs())
            });
            worst_before_singularity = worst_before_singularity.max(diff / scale);
        }
        assert_ne!(out.source, StepSource::Fallback, "step {k}: {report:?}");
    }
    println!("f32 re-plans (step, status, iterations): {report:?}");
    assert!(
        worst_before_singularity < 2e-4,
        "{worst_before_singularity:e}"
    );
    assert_eq!(report.len(), 27);
    assert!(report.iter().all(|r| r.1 == Status::Solved), "{report:?}");
    // Iterations stay few (each costs ≈ 0.6 M instructions on the M4F).
    assert!(report.iter().all(|r| r.2 <= 10), "{report:?}");
}

//! The f32 MPC along the paper run, as the Cortex-M4F firmware runs it: the f64 nominal
//! rounded to f32 (what `firmware-example/build.rs` ships), the recorded states of the host's
//! closed-loop run
//! (`firmware-example/data/mpc_states.rs`), a step every sample. Every re-plan must end
//! `solved` (the firmware's CI gate), checked here on the host first.

use hmpc::scenario::set;
use hmpc_core::models::ScorpioReduced;
use hmpc_core::mpc::condense::HierarchyMode;
use hmpc_core::mpc::controller::StepSource;
use hmpc_core::mpc::nominal_table::NominalTable;
use hmpc_core::mpc::scorpio::{self, ScorpioMpc10, ScorpioSolver10};
use hmpc_core::nominal::{NominalGenerator, NominalSettings, NominalStage};
use hmpc_core::qcqp::Status;
use hmpc_core::task::{LinearTrajectory, TaskSet};
use nalgebra::SVector;

use crate::common::nominal_state;

#[allow(dead_code)] // the recording also names its source, unused here
mod recorded {
    include!("../../firmware-example/data/mpc_states.rs");
}

/// The paper's nominal in f64 over `steps` samples and a horizon past them, and its stages
/// rounded to f32 (what the firmware's table holds).
fn paper_nominal(
    steps: usize,
) -> (
    Vec<NominalStage<f64, 8, 4, 4, 2>>,
    Vec<NominalStage<f32, 8, 4, 4, 2>>,
) {
    let q0 = SVector::<f64, 8>::from(ScorpioReduced::PAPER_INITIAL);
    let mut generator = NominalGenerator::<f64, 8, 4, 4, 2>::new(q0, SVector::zeros());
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
    (nominal, stages)
}

/// The firmware's view of f32 stages: the table from sample 0 at the paper's period.
fn f32_table<'a>(
    stages: &'a [NominalStage<f32, 8, 4, 4, 2>],
    tasks: &'a TaskSet<f32, 2>,
    trajectory: &'a LinearTrajectory<f32, 2>,
) -> NominalTable<'a, f32, LinearTrajectory<f32, 2>, 8, 4, 4, 2> {
    NominalTable {
        stages,
        tasks,
        trajectory,
        t0: 0.0,
        dt: scorpio::DT as f32,
    }
}

#[test]
fn f32_replans_along_the_paper_run_all_solve() {
    let tasks = scorpio::paper_tasks::<f32>().unwrap();
    let trajectory = scorpio::paper_trajectory::<f32>();
    let (_, stages) = paper_nominal(recorded::STATES.len());
    let table = f32_table(&stages, &tasks, &trajectory);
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

/// The binding scenario (`scenarios/paper-binding.toml`: the elbow weighted 100 times the
/// wrist, a strong hierarchy with penalty 1e5) in f32 along the nominal's states, as
/// `scripts/firmware-report.sh --mpc --scenario` runs it: the hierarchy binds in most plans and
/// nearly all of them should end `solved`. With the hierarchy rows in m² only 7 of the 27 do;
/// with the rows in the cost's units (branch `wip/hierarchy-cost-units`) 24 do, but the paper's
/// closed loop on the MCU then misses a deadline (`docs/paper-notes.md`, "Elastic hierarchy").
#[test]
#[ignore = "the binding scenario's f32 plans are an open problem of issue #17"]
fn f32_replans_of_the_binding_scenario_nearly_all_solve() {
    let file = set::load_file("../scenarios/paper-binding.toml".as_ref(), &[]).unwrap();
    let scenario = file.build::<ScorpioReduced, 8, 4, 4, 2>().unwrap();
    let mut settings = scorpio::paper_settings::<f32, { scorpio::NA }>();
    settings.condense.hierarchy = match scenario.mpc.condense.hierarchy {
        HierarchyMode::Elastic { penalty } => HierarchyMode::Elastic {
            penalty: penalty as f32,
        },
        other => panic!("the binding scenario's hierarchy is elastic, not {other:?}"),
    };
    settings.condense.hierarchy_margin = scenario.mpc.condense.hierarchy_margin as f32;
    let paper = scorpio::paper_tasks::<f32>().unwrap();
    let mut tasks = TaskSet::new();
    for (task, weighted) in paper.tasks().iter().zip(scenario.tasks.tasks()) {
        tasks
            .push(task.with_weight(weighted.weight as f32).unwrap())
            .unwrap();
    }
    assert_eq!(tasks.tasks()[1].weight, 100.0 * tasks.tasks()[0].weight);
    let trajectory = scorpio::paper_trajectory::<f32>();
    let steps = 80;
    let (nominal, stages) = paper_nominal(steps);
    let table = f32_table(&stages, &tasks, &trajectory);
    let mut mpc = Box::new(ScorpioMpc10::<f32>::new(settings, tasks.clone()));
    let mut solver = Box::new(ScorpioSolver10::<f32>::new(scorpio::solver_settings()));
    let mut report = Vec::new();
    let mut bound = 0;
    let mut fallbacks = 0;
    for k in 0..steps {
        let state = nominal_state(&nominal, k).cast::<f32>();
        let out = mpc
            .step(&scorpio::MODEL, &table, solver.as_mut(), k, &state)
            .unwrap();
        if let Some(summary) = out.solve {
            report.push((k, summary.status, summary.iterations));
            // A bound plan: some hierarchy row at zero (within f32 rounding) at the solution.
            if mpc.qcqp.max_hierarchy_value(&mpc.solution).unwrap() > -1e-3 {
                bound += 1;
            }
        }
        if out.source == StepSource::Fallback {
            fallbacks += 1;
        }
    }
    println!("f32 binding re-plans (step, status, iterations): {report:?}, {bound} bound");
    assert_eq!(report.len(), 27);
    // 24 of 27 measured; the three others (steps 36, 63 and 75) run out of f32 digits in the
    // interior point and fall back to the WBC for their 3 steps each.
    let solved = report.iter().filter(|r| r.1 == Status::Solved).count();
    assert!(solved >= 24, "{solved} of 27 solved: {report:?}");
    assert!(fallbacks <= 3 * (27 - solved), "{fallbacks} fallback steps");
    assert!(
        bound * 2 > report.len(),
        "{bound} of {} bound",
        report.len()
    );
}

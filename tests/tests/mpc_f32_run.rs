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
use hmpc_core::mpc::realtime::plan_ahead;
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
/// nearly all of them end `solved`. With the hierarchy rows in m² only 7 of the 27 did; in the
/// cost's units (`HierarchyMode::row_scale`) 24, and 26 since the active set takes one Newton
/// step per correction of its working set.
#[test]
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
    // 26 of 27 measured; the other (step 36) runs out of f32 digits in the interior point and
    // falls back to the WBC for its 3 steps.
    let solved = report.iter().filter(|r| r.1 == Status::Solved).count();
    assert!(solved >= 26, "{solved} of 27 solved: {report:?}");
    assert!(fallbacks <= 3 * (27 - solved), "{fallbacks} fallback steps");
    assert!(
        bound * 2 > report.len(),
        "{bound} of {} bound",
        report.len()
    );
}

/// The paper's closed loop on the MCU (`hmpc pil`): the states one of its runs measured
/// (`tests/data/pil-closed-loop-states.csv`, its `pil.csv`), planned from as the firmware
/// plans, a lead of three samples, in f32. Late in that run the hierarchy binds; every plan
/// must still settle by the active set (an interior-point plan there once took 9.3 M
/// instructions and missed its deadline): at sample 66 the f32 Newton steps stall above
/// √ε(1 + ‖z‖) on the right working set, which counts as converged (`working_set::settle`).
#[test]
fn f32_replans_along_the_mcu_closed_loop_settle_by_the_active_set() {
    let text = std::fs::read_to_string("data/pil-closed-loop-states.csv").unwrap();
    let states: Vec<SVector<f32, 16>> = text
        .lines()
        .skip(1)
        .map(|line| {
            let v: Vec<f32> = line.split(',').map(|c| c.parse().unwrap()).collect();
            SVector::from_fn(|j, _| v[1 + j])
        })
        .collect();
    assert_eq!(states.len(), 81, "80 periods and the final state");
    let tasks = scorpio::paper_tasks::<f32>().unwrap();
    let trajectory = scorpio::paper_trajectory::<f32>();
    let (_, stages) = paper_nominal(states.len());
    let table = f32_table(&stages, &tasks, &trajectory);
    let mut mpc = Box::new(ScorpioMpc10::<f32>::new(
        scorpio::paper_settings(),
        tasks.clone(),
    ));
    let mut solver = Box::new(ScorpioSolver10::<f32>::new(scorpio::solver_settings()));
    let mut report = Vec::new();
    let mut with_slack = 0;
    for k in (0..80).step_by(3) {
        let lead = if k == 0 { 0 } else { 3 };
        let (summary, _) = plan_ahead(
            mpc.as_mut(),
            &scorpio::MODEL,
            &table,
            solver.as_mut(),
            k,
            &states[k],
            lead,
        );
        let summary = summary.unwrap();
        report.push((k, summary.status, summary.active_set));
        if mpc.solution[40] > 0.0 {
            with_slack += 1;
        }
    }
    assert_eq!(report.len(), 27);
    assert!(
        report.iter().all(|r| r.1 == Status::Solved && r.2),
        "{report:?}"
    );
    // The hierarchy binds (the elastic slack above 0) in the late plans: 63, 66 and 78.
    assert!(
        with_slack >= 3,
        "{with_slack} plans with a slack: {report:?}"
    );
}

//! The safety layer against the bad samples and settings of the issue "Safe under bad samples":
//! glitches are rejected with the safe output and never reach the next plan, every torque is
//! within its limit on every path, bad settings are refused by name, and a failed build leaves
//! no half-shifted plan. (Each reproducer returned a kN·m torque, a solved plan from a glitch,
//! or an accepted bad setting before the layer.)

use crate::common::{nominal_state, FailOnce};
use hmpc::mpc_run::nominal_stages;
use hmpc::scenario::Scenario;
use hmpc_core::models::ScorpioReduced;
use hmpc_core::mpc::controller::{MpcError, SettingsError, StepSource};
use hmpc_core::mpc::nominal_table::NominalTable;
use hmpc_core::mpc::scorpio::{self, np10, ScorpioMpc10, ScorpioSolver10};
use hmpc_core::nominal::{NominalGenerator, NominalSettings};
use hmpc_core::qcqp::Status;
use hmpc_core::safety::SampleError;
use hmpc_core::task::{TaskReference, TaskTrajectory};

use hmpc_core::wbc::Wbc;
use nalgebra::SVector;

type X = np10::State<f64>;

fn setup() -> (
    Scenario<ScorpioReduced, 8, 4, 4, 2>,
    Vec<np10::NominalStage<f64>>,
) {
    let scenario = Scenario::paper();
    let stages = nominal_stages(&scenario, scenario.horizon).unwrap();
    (scenario, stages)
}

fn controller(
    settings: np10::Settings<f64>,
) -> (Box<ScorpioMpc10<f64>>, Box<ScorpioSolver10<f64>>) {
    (
        Box::new(ScorpioMpc10::new(settings, scorpio::paper_tasks().unwrap())),
        Box::new(ScorpioSolver10::new(scorpio::solver_settings())),
    )
}

/// Steps 0..n on the nominal states, as a plant that follows the nominal would report them.
fn run_to(
    mpc: &mut ScorpioMpc10<f64>,
    solver: &mut ScorpioSolver10<f64>,
    table: &NominalTable<'_, f64, hmpc::scenario::Trajectory<2>, 8, 4, 4, 2>,
    stages: &[np10::NominalStage<f64>],
    n: usize,
) -> SVector<f64, 4> {
    let mut torque = SVector::zeros();
    for i in 0..n {
        let out = mpc
            .step(&ScorpioReduced, table, solver, i, &nominal_state(stages, i))
            .unwrap();
        torque = out.torque;
    }
    torque
}

#[test]
fn a_glitch_is_rejected_with_the_plans_input_and_never_reaches_the_next_plan() {
    let (scenario, stages) = setup();
    let table = scenario.nominal_table(&stages);
    let (mut clean, mut clean_solver) = controller(scorpio::paper_settings());
    run_to(&mut clean, &mut clean_solver, &table, &stages, 31);
    let clean_31 = clean
        .step(
            &ScorpioReduced,
            &table,
            clean_solver.as_mut(),
            31,
            &nominal_state(&stages, 31),
        )
        .unwrap();
    for (joint, glitch) in [(0, 10.0), (1, 1e6), (0, 3.0), (4, -3.0)] {
        let (mut mpc, mut solver) = controller(scorpio::paper_settings());
        let before = run_to(&mut mpc, &mut solver, &table, &stages, 30);
        // Sample 30, where a re-plan is due, reads joint `joint` off by `glitch`.
        let mut x = nominal_state(&stages, 30);
        x[joint] += glitch;
        let out = mpc
            .step(&ScorpioReduced, &table, solver.as_mut(), 30, &x)
            .unwrap();
        assert!(
            matches!(out.source, StepSource::Rejected(_)),
            "joint {joint} + {glitch}: {:?}",
            out.source
        );
        assert!(
            out.torque.amax() <= 2.0 * before.amax(),
            "joint {joint} + {glitch}: {} N m after {} N m",
            out.torque.amax(),
            before.amax()
        );
        // Sample 31 is good: a re-plan from it, solved as the clean run's plans are, with the
        // clean run's torque to within the shift of its plan start.
        let next = mpc
            .step(
                &ScorpioReduced,
                &table,
                solver.as_mut(),
                31,
                &nominal_state(&stages, 31),
            )
            .unwrap();
        assert_eq!(next.source, StepSource::Replanned);
        let solve = next.solve.unwrap();
        assert_eq!(solve.status, Status::Solved);
        assert_eq!(
            solve.iterations, 0,
            "the active-set method solves it, as every clean plan"
        );
        let d = (next.torque - clean_31.torque).amax();
        assert!(
            d <= 0.05 * clean_31.torque.amax(),
            "{} vs {}",
            next.torque,
            clean_31.torque
        );
        assert_eq!(mpc.safety_counters().rejected_samples, 1);
    }
}

#[test]
fn an_f32_glitch_does_not_cost_the_next_re_plan_more_than_a_clean_one() {
    let tasks = scorpio::paper_tasks::<f32>().unwrap();
    let trajectory = scorpio::paper_trajectory::<f32>();
    let q0 = SVector::from(ScorpioReduced::PAPER_INITIAL.map(|v| v as f32));
    let mut stages32 = vec![np10::NominalStage::<f32>::zeros(); 80 + 11];
    NominalGenerator::<f32, 8, 4, 4, 2>::new(q0, SVector::zeros())
        .fill_window(
            &ScorpioReduced,
            &tasks,
            &trajectory,
            &NominalSettings::with_period(0.01f32),
            0,
            &mut stages32,
        )
        .unwrap();
    let table = NominalTable {
        stages: &stages32,
        tasks: &tasks,
        trajectory: &trajectory,
        t0: 0.0f32,
        dt: 0.01,
    };
    let state = |i: usize| {
        let mut x = np10::State::<f32>::zeros();
        x.fixed_rows_mut::<8>(0).copy_from(&stages32[i].q);
        x.fixed_rows_mut::<8>(8).copy_from(&stages32[i].qd);
        x
    };
    // The clean run's re-plans, then a +3 rad glitch at a re-plan sample on several joints:
    // every later re-plan solves in no more iterations than the clean run's worst.
    let run = |glitch: Option<(usize, usize)>| {
        let mut mpc = Box::new(ScorpioMpc10::<f32>::new(
            scorpio::paper_settings(),
            tasks.clone(),
        ));
        let mut solver = Box::new(ScorpioSolver10::<f32>::new(scorpio::solver_settings()));
        let mut solves = Vec::new();
        for i in 0..80 {
            let mut x = state(i);
            if let Some((joint, at)) = glitch {
                if i == at {
                    x[joint] += 3.0;
                }
            }
            let out = mpc
                .step(&ScorpioReduced, &table, solver.as_mut(), i, &x)
                .unwrap();
            if glitch.is_none_or(|(_, at)| i > at) {
                solves.extend(out.solve);
            }
        }
        solves
    };
    let clean = run(None);
    let clean_worst = clean.iter().map(|s| s.iterations).max().unwrap();
    for glitch in [(0, 30), (1, 30), (1, 54), (5, 57), (4, 63)] {
        for s in run(Some(glitch)) {
            assert_eq!(s.status, Status::Solved, "glitch {glitch:?}");
            assert!(
                s.iterations <= clean_worst,
                "glitch {glitch:?}: {} iterations, clean {clean_worst}",
                s.iterations
            );
        }
    }
}

#[test]
fn every_torque_is_within_its_limit_on_every_path() {
    let (scenario, stages) = setup();
    let table = scenario.nominal_table(&stages);
    let mut settings = scorpio::paper_settings();
    settings.torque_limit = Some(SVector::repeat(1.0));
    let (mut mpc, mut solver) = controller(settings);
    // Good samples (plans and, where the tight limit makes a plan fail, the WBC fallback), then
    // absurd ones (rejected), then good again.
    for i in 0..40 {
        let mut x: X = nominal_state(&stages, i);
        if (20..25).contains(&i) {
            x.fixed_rows_mut::<8>(0).fill(1e6);
            x.fixed_rows_mut::<8>(8).fill(1e6);
        }
        let out = mpc
            .step(&ScorpioReduced, &table, solver.as_mut(), i, &x)
            .unwrap();
        assert!(
            out.torque.amax() <= 1.0,
            "sample {i}: {} ({:?})",
            out.torque,
            out.source
        );
    }
    // The WBC alone at an extreme state: clamped, finite.
    let mut wbc = Wbc::<f64, 8, 4, 4, 2>::new();
    wbc.torque_limit = SVector::repeat(50.0);
    let refs: Vec<TaskReference<f64>> = (0..2)
        .map(|k| scenario.trajectory.reference(k, 0.5).unwrap())
        .collect();
    let q = SVector::<f64, 8>::from(ScorpioReduced::PAPER_INITIAL);
    let qd = SVector::<f64, 8>::repeat(1e3);
    if let Ok(gamma) = wbc.compute(
        &ScorpioReduced,
        &scenario.tasks,
        &refs,
        &q,
        &qd,
        &Default::default(),
    ) {
        assert!(gamma.amax() <= 50.0, "{gamma}");
    }
}

#[test]
fn bad_settings_are_refused_by_name_before_anything_changes() {
    let (scenario, stages) = setup();
    let table = scenario.nominal_table(&stages);
    let x = nominal_state(&stages, 0);
    type Change = Box<dyn Fn(&mut np10::Settings<f64>)>;
    let cases: Vec<(Change, SettingsError)> = vec![
        (
            Box::new(|s| s.linearisation.dt = 0.0),
            SettingsError::Named("linearisation.dt"),
        ),
        (
            Box::new(|s| s.linearisation.dt = -0.01),
            SettingsError::Named("linearisation.dt"),
        ),
        (
            Box::new(|s| s.linearisation.baumgarte = -100.0),
            SettingsError::Named("linearisation.baumgarte"),
        ),
        (
            Box::new(|s| s.torque_limit = Some(SVector::from([f64::NAN, 1.0, 1.0, 1.0]))),
            SettingsError::TorqueLimit { index: 0 },
        ),
        (
            Box::new(|s| s.torque_limit = Some(SVector::from([1.0, 1.0, -1.0, 1.0]))),
            SettingsError::TorqueLimit { index: 2 },
        ),
        (
            Box::new(|s| s.execution_steps = 11),
            SettingsError::Named("execution_steps"),
        ),
        (
            Box::new(|s| s.execution_steps = 0),
            SettingsError::Named("execution_steps"),
        ),
    ];
    for (change, expected) in cases {
        let mut settings = scorpio::paper_settings();
        change(&mut settings);
        assert_eq!(
            ScorpioMpc10::try_new(settings, scorpio::paper_tasks().unwrap()).err(),
            Some(expected)
        );
        let (mut mpc, mut solver) = controller(settings);
        let r = mpc.step(&ScorpioReduced, &table, solver.as_mut(), 0, &x);
        assert_eq!(r.err(), Some(MpcError::Settings(expected)));
        assert_eq!(mpc.plan_start(), 0);
        assert!(
            mpc.predicted_state(1).is_none(),
            "{expected:?}: a plan was made"
        );
    }
}

/// Each of the MPC's real-valued settings is checked against its whole range, by name: a
/// value that must be positive refuses 0, one that must be non-negative accepts 0, and every
/// one refuses a negative value, NaN and +∞ (`+∞` also where positivity alone is asked, as a
/// weight or rate: only the velocity limit may be infinite, meaning none).
#[test]
fn every_real_mpc_setting_is_checked_over_its_range() {
    use hmpc_core::mpc::condense::HierarchyMode;
    type Field = fn(&mut np10::Settings<f64>, f64);
    // (name, setter, 0 allowed, +∞ allowed)
    let fields: [(&str, Field, bool, bool); 12] = [
        (
            "linearisation.dt",
            |s, v| s.linearisation.dt = v,
            false,
            false,
        ),
        (
            "linearisation.baumgarte",
            |s, v| s.linearisation.baumgarte = v,
            true,
            false,
        ),
        (
            "condense.input_regularisation",
            |s, v| s.condense.input_regularisation = v,
            false,
            false,
        ),
        (
            "condense.terminal_weight",
            |s, v| s.condense.terminal_weight = v,
            true,
            false,
        ),
        (
            "condense.hierarchy_margin",
            |s, v| s.condense.hierarchy_margin = v,
            true,
            false,
        ),
        (
            "condense.velocity_increment_weight",
            |s, v| s.condense.velocity_increment_weight = v,
            true,
            false,
        ),
        (
            "condense.hierarchy",
            |s, v| s.condense.hierarchy = HierarchyMode::Elastic { penalty: v },
            false,
            false,
        ),
        (
            "condense.velocity_limit",
            |s, v| s.condense.velocity_limit = Some(v),
            false,
            true,
        ),
        ("force_weight", |s, v| s.force_weight = v, true, false),
        (
            "wbc.top_task_damping",
            |s, v| s.wbc.top_task_damping = v,
            true,
            false,
        ),
        (
            "wbc.lower_task_damping",
            |s, v| s.wbc.lower_task_damping = v,
            true,
            false,
        ),
        (
            "wbc.joint_damping",
            |s, v| s.wbc.joint_damping = v,
            true,
            false,
        ),
    ];
    for (name, set, zero_ok, infinity_ok) in fields {
        for (value, ok) in [
            (0.5, true),
            (0.0, zero_ok),
            (-1e-9, false),
            (f64::NAN, false),
            (f64::INFINITY, infinity_ok),
        ] {
            let mut settings = scorpio::paper_settings();
            set(&mut settings, value);
            let expected = if ok {
                Ok(())
            } else {
                Err(SettingsError::Named(name))
            };
            assert_eq!(settings.check(10), expected, "{name} = {value}");
        }
    }
}

/// A rejected sample's torque is the solved plan's input for that sample when the plan covers
/// it: bit for bit what a good sample there gives (the plan's samples 1 and 2: its second and
/// third input blocks). After a plan whose solve failed (its torque the WBC fallback's), it is
/// the last command sent, not the unsolved plan's input.
#[test]
fn a_rejected_sample_gets_the_solved_plans_input_or_else_the_last_command() {
    let (scenario, stages) = setup();
    let table = scenario.nominal_table(&stages);
    let x = |i: usize| nominal_state(&stages, i);
    let bad = X::from_element(f64::NAN);
    let ne = scorpio::paper_settings::<f64, 4>().execution_steps;
    assert_eq!(ne, 3);
    // Plans start at sample 5 (not 0: the plan's own index is subtracted).
    let start = 5;
    let (mut good, mut good_solver) = controller(scorpio::paper_settings());
    let planned: Vec<_> = (start..start + ne)
        .map(|i| {
            good.step(&ScorpioReduced, &table, good_solver.as_mut(), i, &x(i))
                .unwrap()
        })
        .collect();
    assert_eq!(planned[0].source, StepSource::Replanned);
    assert_eq!(planned[1].source, StepSource::Planned);
    let (mut mpc, mut solver) = controller(scorpio::paper_settings());
    mpc.step(&ScorpioReduced, &table, solver.as_mut(), start, &x(start))
        .unwrap();
    for (k, expected) in planned.iter().enumerate().skip(1) {
        let out = mpc
            .step(&ScorpioReduced, &table, solver.as_mut(), start + k, &bad)
            .unwrap();
        assert!(matches!(out.source, StepSource::Rejected(_)), "{out:?}");
        assert_eq!(out.torque, expected.torque, "plan sample {k}");
        assert_ne!(out.torque, planned[k - 1].torque, "plan sample {k}");
    }
    // The plan at N_e fails: the WBC's torque is sent, and a rejected sample repeats it.
    let (mut mpc, _) = controller(scorpio::paper_settings());
    let mut failing = FailOnce::new(1);
    for i in 0..ne {
        mpc.step(&ScorpioReduced, &table, &mut failing, i, &x(i))
            .unwrap();
    }
    let fallback = mpc
        .step(&ScorpioReduced, &table, &mut failing, ne, &x(ne))
        .unwrap();
    assert_eq!(fallback.source, StepSource::Fallback);
    let out = mpc
        .step(&ScorpioReduced, &table, &mut failing, ne + 1, &bad)
        .unwrap();
    assert!(matches!(out.source, StepSource::Rejected(_)), "{out:?}");
    assert_eq!(out.torque, fallback.torque);
}

/// A step is due for a re-plan by the sample's index alone: a second sample at the plan's own
/// index (a new measurement, not an exact repeat, which is rejected as stale) reads the plan
/// (no solve), an earlier index (a restart of the sample clock) re-plans, from a cold start.
#[test]
fn the_same_sample_again_reads_the_plan_and_an_earlier_one_replans() {
    let (scenario, stages) = setup();
    let table = scenario.nominal_table(&stages);
    let x = |i: usize| nominal_state(&stages, i);
    let (mut mpc, mut solver) = controller(scorpio::paper_settings());
    let first = mpc
        .step(&ScorpioReduced, &table, solver.as_mut(), 3, &x(3))
        .unwrap();
    assert_eq!(first.source, StepSource::Replanned);
    let mut remeasured = x(3);
    remeasured[0] += 1e-6;
    let again = mpc
        .step(&ScorpioReduced, &table, solver.as_mut(), 3, &remeasured)
        .unwrap();
    assert_eq!(again.source, StepSource::Planned);
    assert!(again.solve.is_none());
    assert_eq!(again.torque, first.torque);
    let earlier = mpc
        .step(&ScorpioReduced, &table, solver.as_mut(), 1, &x(1))
        .unwrap();
    assert_eq!(earlier.source, StepSource::Replanned);
    assert_eq!(mpc.plan_start(), 1);
    // With no warm start (the solution lies ahead of the sample): the plan of a controller
    // that starts at sample 1.
    let (mut fresh, mut fresh_solver) = controller(scorpio::paper_settings());
    let cold = fresh
        .step(&ScorpioReduced, &table, fresh_solver.as_mut(), 1, &x(1))
        .unwrap();
    assert_eq!(earlier.torque, cold.torque);
}

#[test]
fn a_failed_build_leaves_no_half_shifted_plan() {
    let (scenario, stages) = setup();
    // The run's nominal has N + N_p + 1 = 91 samples: a plan at 82 needs up to 92.
    assert_eq!(stages.len(), 91);
    let table = scenario.nominal_table(&stages);
    let (mut mpc, mut solver) = controller(scorpio::paper_settings());
    mpc.plan(
        &ScorpioReduced,
        &table,
        solver.as_mut(),
        79,
        &nominal_state(&stages, 79),
    )
    .unwrap();
    let r = mpc.plan(
        &ScorpioReduced,
        &table,
        solver.as_mut(),
        82,
        &nominal_state(&stages, 82),
    );
    assert!(matches!(r, Err(MpcError::Nominal { index: 91 })), "{r:?}");
    // A step at 80 re-plans from 80 (the plan of 79 was shifted part-way and is gone): the
    // same torque as a controller that planned at 80 from the start.
    let x80 = nominal_state(&stages, 80);
    let ours = mpc
        .step(&ScorpioReduced, &table, solver.as_mut(), 80, &x80)
        .unwrap();
    let (mut fresh, mut fresh_solver) = controller(scorpio::paper_settings());
    let theirs = fresh
        .step(&ScorpioReduced, &table, fresh_solver.as_mut(), 80, &x80)
        .unwrap();
    assert_eq!(ours.source, StepSource::Replanned);
    let d = (ours.torque - theirs.torque).amax();
    assert!(
        d <= 1e-6 * (1.0 + theirs.torque.amax()),
        "{} vs {}",
        ours.torque,
        theirs.torque
    );
}

#[test]
fn persistent_rejections_become_a_sensor_fault_and_a_missing_sample_is_counted() {
    let (scenario, stages) = setup();
    let table = scenario.nominal_table(&stages);
    let (mut mpc, mut solver) = controller(scorpio::paper_settings());
    run_to(&mut mpc, &mut solver, &table, &stages, 5);
    let out = mpc.missing_sample(5).unwrap();
    assert_eq!(out.source, StepSource::Rejected(SampleError::Missing));
    let mut bad = nominal_state(&stages, 6);
    bad[9] = f64::NAN;
    let limit = scorpio::paper_settings::<f64, 4>()
        .safety
        .max_consecutive_rejections;
    let mut last = Ok(out);
    for i in 0..limit {
        last = mpc.step(
            &ScorpioReduced,
            &table,
            solver.as_mut(),
            6 + i as usize,
            &bad,
        );
    }
    assert_eq!(
        last.err(),
        Some(MpcError::SensorFault(SampleError::NonFinite { index: 9 }))
    );
    assert_eq!(mpc.safety_counters().rejected_samples, limit + 1);
    // A good sample ends it.
    let i = 6 + limit as usize;
    let back = mpc.step(
        &ScorpioReduced,
        &table,
        solver.as_mut(),
        i,
        &nominal_state(&stages, i),
    );
    assert!(back.is_ok());
    assert_eq!(mpc.safety_counters().consecutive_rejections, 0);
}

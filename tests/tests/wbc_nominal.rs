//! Nominal trajectories (34)–(35): the constraint-consistent prioritised IK tracks the wrist
//! where it is reachable and keeps the loops closed; windows agree with a full pass.

use hmpc::scenario::{PaperScenario, Scenario, K, NA, NC, NQ};
use hmpc_core::model::RobotModel;
use hmpc_core::models::ScorpioReduced;
use hmpc_core::nominal::{NominalError, NominalGenerator, NominalSettings, NominalStage};
use hmpc_core::task::{TaskSet, TaskTrajectory};
use nalgebra::SVector;

type Stage = NominalStage<f64, NQ, NA, NC, K>;

fn full_nominal(scenario: &PaperScenario) -> Vec<Stage> {
    nominal_with(
        scenario,
        &NominalSettings::with_period(scenario.dt),
        scenario.steps + 1,
    )
}

/// Stages the MPC reads: the run's and a horizon (`N_p + 1 = 11`) past its end.
const WITH_HORIZON: usize = 11;

fn nominal_with(
    scenario: &PaperScenario,
    settings: &NominalSettings<f64>,
    len: usize,
) -> Vec<Stage> {
    window_along(scenario, settings, &scenario.trajectory, len).expect("nominal")
}

/// A fresh generator's window of `len` stages from sample 0 along `trajectory`.
fn window_along<Tr: TaskTrajectory<f64>>(
    scenario: &PaperScenario,
    settings: &NominalSettings<f64>,
    trajectory: &Tr,
    len: usize,
) -> Result<Vec<Stage>, NominalError> {
    let mut generator = NominalGenerator::<f64, NQ, NA, NC, K>::new(scenario.q0, scenario.qd0);
    let mut stages = vec![Stage::zeros(); len];
    generator
        .fill_window(
            &scenario.model,
            &scenario.tasks,
            trajectory,
            settings,
            0,
            &mut stages,
        )
        .map(|()| stages)
}

/// Largest wrist error of the stages' `q` (forward kinematics against the reference: an
/// independent check of the IK).
fn worst_wrist_error(scenario: &PaperScenario, stages: &[Stage]) -> f64 {
    stages
        .iter()
        .map(|s| {
            let reference = scenario.trajectory.reference(0, s.time).unwrap();
            let p = scenario
                .model
                .frame_position(ScorpioReduced::WRIST, &s.q)
                .unwrap();
            (p[0] - reference.position[0])
                .abs()
                .max((p[1] - reference.position[1]).abs())
        })
        .fold(0.0, f64::max)
}

#[test]
fn ik_nominal_tracks_the_wrist_and_keeps_loops_closed() {
    let scenario = Scenario::paper();
    let settings = NominalSettings::with_period(scenario.dt);
    let stages = nominal_with(&scenario, &settings, scenario.steps + 1 + WITH_HORIZON);
    let worst_wrist = worst_wrist_error(&scenario, &stages);
    let mut worst_loop: f64 = 0.0;
    let mut worst_elbow: f64 = 0.0;
    for s in &stages {
        let mut r = SVector::<f64, NC>::zeros();
        scenario.model.loop_residual(&s.q, &mut r);
        worst_loop = worst_loop.max(r.amax());
        worst_elbow = worst_elbow.max(s.task_residual[1].amax());
        assert!(s
            .gamma
            .iter()
            .chain(s.constraint_force.iter())
            .all(|v| v.is_finite()));
    }
    println!("nominal: max wrist error {worst_wrist:.3e} m, max loop residual {worst_loop:.3e} m, max elbow residual {worst_elbow:.3e} m (the run and a horizon past it)");
    // Measured 2.3e-16 m: the top task holds to rounding, also past the elbow's reach.
    assert!(worst_wrist < 1e-12, "wrist {worst_wrist}");
    assert!(worst_loop < 1e-6, "loop {worst_loop}");
    // Velocities are differences over Δt (35).
    for w in stages.windows(2) {
        let v = (w[1].q - w[0].q) / scenario.dt;
        assert!((v - w[1].qd).amax() < 1e-9);
    }
}

/// Without the top-task iterations the damped elbow steps, first-order in the wrist's null
/// space only, move the wrist once the elbow is past its reach: the setting is what holds it.
#[test]
fn top_task_iterations_hold_the_wrist_past_the_elbow_singularity() {
    let scenario = Scenario::paper();
    let mut settings = NominalSettings::with_period(scenario.dt);
    settings.top_task_iterations = 0;
    let stages = nominal_with(&scenario, &settings, scenario.steps + 1 + WITH_HORIZON);
    let without = worst_wrist_error(&scenario, &stages);
    println!("nominal without top-task iterations: max wrist error {without:.3e} m");
    // Measured 1.8e-2 m (from sample 81, where the reference rests at its end point).
    assert!(without > 1e-3, "{without}");
}

#[test]
fn receding_windows_match_the_full_nominal() {
    let scenario = Scenario::paper();
    let full = full_nominal(&scenario);
    let settings = NominalSettings::with_period(scenario.dt);
    let mut generator = NominalGenerator::<f64, NQ, NA, NC, K>::new(scenario.q0, scenario.qd0);
    let mut window = [Stage::zeros(); 11];
    for start in (0..78).step_by(3).chain([5usize]) {
        generator
            .fill_window(
                &scenario.model,
                &scenario.tasks,
                &scenario.trajectory,
                &settings,
                start,
                &mut window,
            )
            .unwrap();
        for (j, s) in window.iter().enumerate() {
            assert_eq!(s.index, start + j);
            if let Some(f) = full.get(start + j) {
                assert!(
                    (s.q - f.q).amax() < 1e-12 && (s.gamma - f.gamma).amax() < 1e-9,
                    "stage {}",
                    start + j
                );
            }
        }
    }
}

#[test]
fn f32_nominal_follows_f64() {
    let scenario = Scenario::paper();
    let full = full_nominal(&scenario);
    let mut tasks32 = hmpc_core::task::TaskSet::<f32, K>::new();
    for t in scenario.tasks.tasks() {
        tasks32
            .push(
                hmpc_core::task::Task::new(t.name, t.frame, t.axes(), &[40.0, 40.0], &[2.0, 2.0])
                    .unwrap(),
            )
            .unwrap();
    }
    let traj = hmpc_core::mpc::scorpio::paper_trajectory::<f32>();
    let mut generator =
        NominalGenerator::<f32, NQ, NA, NC, K>::new(scenario.q0.cast(), scenario.qd0.cast());
    let mut settings = NominalSettings::<f32>::with_period(0.01);
    settings.step_tolerance = 1e-6;
    let mut stages = vec![NominalStage::<f32, NQ, NA, NC, K>::zeros(); 81 + WITH_HORIZON];
    generator
        .fill_window(&scenario.model, &tasks32, &traj, &settings, 0, &mut stages)
        .unwrap();
    // Where both tasks are reachable (t ≤ 0.6 s) f32 follows the f64 path; past the elbow's
    // reach the singular configuration (pitch2 → 0) amplifies rounding (f32 may leave it on
    // the other side), so there only the wrist tracking is compared with its reference.
    let worst = stages
        .iter()
        .zip(full.iter())
        .filter(|(_, b)| b.time <= 0.6)
        .map(|(a, b)| (a.q.cast::<f64>() - b.q).amax())
        .fold(0.0, f64::max);
    let worst_wrist = stages
        .iter()
        .map(|s| s.task_residual[0].amax() as f64)
        .fold(0.0, f64::max);
    println!("f32 vs f64 nominal: max |Δq| = {worst:.2e} rad (t ≤ 0.6 s); f32 wrist residual {worst_wrist:.2e} m");
    // Measured 3.1e-6 rad, and a wrist residual of 1.2e-7 m over the run and a horizon past
    // it (without the top-task iterations f32 lost up to 2 cm of it from t = 0.77 s).
    assert!(worst < 1e-4, "{worst}");
    assert!(worst_wrist < 1e-5, "f32 wrist {worst_wrist}");
}

/// The paper's one Gauss–Newton step per sample: each task's increment is compensated by the
/// steps of the tasks above it (`x^d − f(q) − J Σ Δq_j`), so the step solves the linearised
/// hierarchy and what remains of a reachable task is the linearisation error, second order in
/// the motion per sample: halving `Δt` quarters the elbow's residual. Without the compensation
/// the elbow's step ignores what the wrist's step did to it, a first-order error that only
/// halves. Undamped lower tasks (the default damping of 1e-2 leaves a first-order residual of
/// its own) and no top-task iterations, on the samples where the elbow is reachable (t ≤ 0.6 s).
#[test]
fn one_newton_step_leaves_a_second_order_residual() {
    let scenario = Scenario::paper();
    let worst_elbow = |refine: usize| {
        let mut settings = NominalSettings::with_period(scenario.dt / refine as f64);
        settings.newton_iterations = 1;
        settings.top_task_iterations = 0;
        settings.lower_task_damping = 1e-10;
        nominal_with(&scenario, &settings, scenario.steps * refine + 1)
            .iter()
            .filter(|s| s.time <= 0.6)
            .map(|s| s.task_residual[1].amax())
            .fold(0.0, f64::max)
    };
    let residuals = [1, 2, 4].map(worst_elbow);
    println!(
        "one Newton step: max elbow residual {:.3e}, {:.3e}, {:.3e} m at Δt, Δt/2, Δt/4 (t ≤ 0.6 s)",
        residuals[0], residuals[1], residuals[2]
    );
    // Measured 9.2e-6, 2.3e-6, 5.7e-7 m (ratios 4.0); without the compensation 1.5e-3, 7.5e-4,
    // 3.7e-4 (ratios 2.0). 3 lies between the orders.
    for pair in residuals.windows(2) {
        assert!(
            pair[0] > 3.0 * pair[1],
            "halving Δt: elbow residual {:e} -> {:e}, ratio {:.2} (second order: 4)",
            pair[0],
            pair[1],
            pair[0] / pair[1]
        );
    }
}

/// `reset` restarts the generator from a new initial state: the windows it gives are a fresh
/// generator's from that state, also for a window before the cursor of the old run.
#[test]
fn a_reset_generator_is_a_fresh_one_from_the_new_state() {
    let scenario = Scenario::paper();
    let settings = NominalSettings::with_period(scenario.dt);
    let full = full_nominal(&scenario);
    // Another loop-closed start: the nominal's state at sample 20.
    let (q1, qd1) = (full[20].q, full[20].qd);
    let mut reused = NominalGenerator::<f64, NQ, NA, NC, K>::new(scenario.q0, scenario.qd0);
    let mut fresh = NominalGenerator::<f64, NQ, NA, NC, K>::new(q1, qd1);
    let mut window = [Stage::zeros(); 11];
    let mut expected = [Stage::zeros(); 11];
    let fill = |generator: &mut NominalGenerator<f64, NQ, NA, NC, K>, start, out: &mut [Stage]| {
        generator
            .fill_window(
                &scenario.model,
                &scenario.tasks,
                &scenario.trajectory,
                &settings,
                start,
                out,
            )
            .unwrap()
    };
    fill(&mut reused, 30, &mut window);
    reused.reset(q1, qd1);
    // Stage 0 is the new initial state itself; later stages follow from it bit for bit.
    for start in [0, 4] {
        fill(&mut reused, start, &mut window);
        fill(&mut fresh, start, &mut expected);
        if start == 0 {
            assert_eq!((window[0].q, window[0].qd), (q1, qd1));
        }
        for (a, b) in window.iter().zip(&expected) {
            assert_eq!(
                (a.index, a.q, a.qd, a.gamma),
                (b.index, b.q, b.qd, b.gamma),
                "window at {start}"
            );
        }
    }
}

/// A non-finite initial position or velocity alone is refused at index 0, and each setting
/// outside its documented range alone (`Δt` > 0 and finite, at least one Newton iteration,
/// tolerances and dampings ≥ 0) is `BadSettings`; the bounds themselves (zero tolerances and
/// dampings) are accepted.
#[test]
fn a_non_finite_start_or_a_bad_setting_is_refused() {
    let scenario = Scenario::paper();
    let settings = NominalSettings::with_period(scenario.dt);
    let run = |q0: SVector<f64, NQ>, qd0: SVector<f64, NQ>, settings: &NominalSettings<f64>| {
        let mut generator = NominalGenerator::<f64, NQ, NA, NC, K>::new(q0, qd0);
        let mut window = [Stage::zeros(); 3];
        generator.fill_window(
            &scenario.model,
            &scenario.tasks,
            &scenario.trajectory,
            settings,
            0,
            &mut window,
        )
    };
    let (q0, qd0) = (scenario.q0, scenario.qd0);
    assert_eq!(run(q0, qd0, &settings), Ok(()));
    let mut nan = q0;
    nan[3] = f64::NAN;
    assert_eq!(
        run(nan, qd0, &settings),
        Err(NominalError::NonFinite { index: 0 })
    );
    let mut infinite = qd0;
    infinite[5] = f64::INFINITY;
    assert_eq!(
        run(q0, infinite, &settings),
        Err(NominalError::NonFinite { index: 0 })
    );

    type Spoil = fn(&mut NominalSettings<f64>);
    let bad: [(&str, Spoil); 9] = [
        ("dt = 0", |s| s.dt = 0.0),
        ("dt < 0", |s| s.dt = -0.01),
        ("dt = inf", |s| s.dt = f64::INFINITY),
        ("dt = NaN", |s| s.dt = f64::NAN),
        ("no Newton iteration", |s| s.newton_iterations = 0),
        ("step_tolerance < 0", |s| s.step_tolerance = -1e-12),
        ("top_task_damping < 0", |s| s.top_task_damping = -1e-12),
        ("lower_task_damping < 0", |s| s.lower_task_damping = -1e-12),
        ("relative_tolerance < 0", |s| s.relative_tolerance = -1e-12),
    ];
    for (what, set) in bad {
        let mut s = settings;
        set(&mut s);
        assert_eq!(run(q0, qd0, &s), Err(NominalError::BadSettings), "{what}");
    }
    let mut at_bounds = settings;
    at_bounds.step_tolerance = 0.0;
    at_bounds.top_task_damping = 0.0;
    at_bounds.relative_tolerance = 0.0;
    assert_eq!(run(q0, qd0, &at_bounds), Ok(()));
}

/// A stage reports task terms only for the tasks of its own call: with fewer tasks than the
/// capacity `NT`, the entries past them are zero, not what the WBC (which keeps every slot)
/// computed for a larger task set before.
#[test]
fn a_smaller_task_set_leaves_no_stale_task_terms() {
    let scenario = Scenario::paper();
    let settings = NominalSettings::with_period(scenario.dt);
    let mut generator = NominalGenerator::<f64, NQ, NA, NC, K>::new(scenario.q0, scenario.qd0);
    let mut window = [Stage::zeros(); 3];
    let mut fill = |tasks: &TaskSet<f64, K>, window: &mut [Stage]| {
        generator
            .fill_window(
                &scenario.model,
                tasks,
                &scenario.trajectory,
                &settings,
                10,
                window,
            )
            .unwrap()
    };
    fill(&scenario.tasks, &mut window);
    assert!(window.iter().all(|s| s.task_position[1].amax() > 0.0));
    let mut wrist_only = TaskSet::<f64, K>::new();
    wrist_only.push(scenario.tasks.tasks()[0]).unwrap();
    fill(&wrist_only, &mut window);
    for s in &window {
        assert_eq!(s.task_position[1].amax(), 0.0, "stage {}", s.index);
        assert_eq!(s.task_residual[1].amax(), 0.0, "stage {}", s.index);
        // The wrist's own terms are still there.
        assert!(s.task_position[0].amax() > 0.0);
    }
}

/// The paper's trajectory up to `end` seconds, NaN after: a reference known only so far.
struct KnownUntil<'a, Tr> {
    inner: &'a Tr,
    end: f64,
}

impl<Tr: TaskTrajectory<f64>> TaskTrajectory<f64> for KnownUntil<'_, Tr> {
    fn reference(&self, task: usize, t: f64) -> Option<hmpc_core::task::TaskReference<f64>> {
        let mut r = self.inner.reference(task, t)?;
        if t > self.end {
            r.position = SVector::from_element(f64::NAN);
        }
        Some(r)
    }
}

/// A window reads the trajectory at its own samples only: one that ends at the last known
/// sample is the full trajectory's window, bit for bit; one sample more is refused.
#[test]
fn a_window_reads_the_trajectory_at_its_own_samples_only() {
    let scenario = Scenario::paper();
    let settings = NominalSettings::with_period(scenario.dt);
    // Samples 0 ..= 10 are known.
    let known = KnownUntil {
        inner: &scenario.trajectory,
        end: 10.5 * scenario.dt,
    };
    let window =
        window_along(&scenario, &settings, &known, 11).expect("a window of the known samples");
    let expected = nominal_with(&scenario, &settings, 11);
    for (a, b) in window.iter().zip(&expected) {
        assert_eq!((a.index, a.q, a.qd, a.gamma), (b.index, b.q, b.qd, b.gamma));
    }
    assert!(
        window_along(&scenario, &settings, &known, 12).is_err(),
        "sample 11 is not known"
    );
}

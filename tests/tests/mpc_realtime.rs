//! The MPC split for a real-time loop (`hmpc_core::mpc::realtime`): the plan made ahead from
//! the predicted state takes effect `N_e` samples later; a plan not there in time is a
//! deadline miss that keeps the previous plan, shifted, in force and then the WBC; a rejected
//! sample starts no re-plan; and the host's closed loop on the real-time schedule stays within
//! a fraction of a percent of the instant one on the paper scenario.

use hmpc::mpc_run::{nominal_stages, PaperMpcController, Schedule};
use hmpc::run::run;
use hmpc::scenario::{PaperScenario, Scenario};
use hmpc_core::mpc::controller::{MpcError, StepSource};
use hmpc_core::mpc::realtime::{plan_ahead, ControlTask, PeriodOutput, TorquePlan};
use hmpc_core::mpc::scorpio::{self, np10, ScorpioMpc10, ScorpioSolver10};
use hmpc_core::mpc::solver::SolveSummary;

use crate::common::{nominal_state, perturbation, X};

type Control = ControlTask<
    f64,
    { np10::NQ },
    { np10::NA },
    { np10::NC },
    { np10::NX },
    { np10::NU },
    { np10::NT },
    { np10::K },
    { np10::NP },
>;
type Plan = TorquePlan<f64, { np10::NA }, { np10::NP }>;
type Output = PeriodOutput<f64, { np10::NA }>;

/// The paper scenario's controller split as on a real-time target: the planner (the MPC and
/// its solver) and the control task, over the nominal trajectory they share.
struct PaperLoop {
    scenario: PaperScenario,
    stages: Vec<np10::NominalStage<f64>>,
    /// `N_e`: samples from a re-plan's request to its start.
    ne: usize,
    mpc: Box<ScorpioMpc10<f64>>,
    solver: Box<ScorpioSolver10<f64>>,
    control: Box<Control>,
}

impl PaperLoop {
    fn new() -> Self {
        let scenario = Scenario::paper();
        let stages = nominal_stages(&scenario, scenario.horizon).unwrap();
        let settings = scorpio::paper_settings();
        let tasks = scorpio::paper_tasks().unwrap();
        Self {
            scenario,
            stages,
            ne: settings.execution_steps,
            mpc: Box::new(ScorpioMpc10::new(settings, tasks.clone())),
            solver: Box::new(ScorpioSolver10::new(scorpio::solver_settings())),
            control: Box::new(Control::new(settings, tasks)),
        }
    }

    /// The nominal state at sample `i`.
    fn nominal(&self, i: usize) -> X {
        nominal_state(&self.stages, i)
    }

    /// The plan made at sample `index` from `state` for the start `index + lead`
    /// (`plan_ahead`).
    fn plan(
        &mut self,
        index: usize,
        state: &X,
        lead: usize,
    ) -> (Result<SolveSummary<f64>, MpcError>, Plan) {
        let table = self.scenario.nominal_table(&self.stages);
        let (mpc, solver) = (self.mpc.as_mut(), self.solver.as_mut());
        plan_ahead(
            mpc,
            &self.scenario.model,
            &table,
            solver,
            index,
            state,
            lead,
        )
    }

    /// The control task's period `index` with its sample and the plan handed over, if any.
    fn period(&mut self, index: usize, sample: Option<&X>, plan: Option<Plan>) -> Output {
        let table = self.scenario.nominal_table(&self.stages);
        self.control
            .period(&self.scenario.model, &table, index, sample, plan)
            .unwrap()
    }
}

#[test]
fn the_real_time_schedule_tracks_as_the_instant_one_on_the_paper_scenario() {
    let scenario = Scenario::paper();
    let mut instant = PaperMpcController::paper(scorpio::paper_settings(), false, None).unwrap();
    let a = run(&scenario, &mut instant, &mut |_, _| {}).unwrap();
    let mut ahead = PaperMpcController::paper(scorpio::paper_settings(), false, None)
        .unwrap()
        .with_schedule(Schedule::RealTime);
    let b = run(&scenario, &mut ahead, &mut |_, _| {}).unwrap();
    let (ea, eb) = (
        hmpc::metrics::Metrics::of(&a).accumulated_error_norm,
        hmpc::metrics::Metrics::of(&b).accumulated_error_norm,
    );
    // Planning from a prediction 30 ms old costs little on this run (measured +0.3 %) …
    assert!((eb - ea).abs() / ea < 0.01, "instant {ea}, real-time {eb}");
    // … and nothing fell back.
    assert_eq!(ahead.fallback_steps, 0);
    // But the plans are not the instant ones (a schedule that changed nothing is a bug).
    assert!(a.samples[4].gamma != b.samples[4].gamma);
}

#[test]
fn a_plan_takes_effect_at_its_start_and_a_late_one_is_a_deadline_miss() {
    let mut rig = PaperLoop::new();
    let ne = rig.ne;
    let stages = rig.stages.clone();
    let x = |i: usize| nominal_state(&stages, i) + perturbation(1e-3);

    // The first plan, from sample 0, in force at once.
    assert!(!rig.control.has_plan() && !rig.control.awaiting_plan());
    let (summary, first) = rig.plan(0, &x(0), 0);
    assert!(summary.is_ok() && first.is_solved() && first.start() == 0);
    let out = rig.period(0, Some(&x(0)), Some(first));
    assert_eq!(out.source, StepSource::Replanned);
    assert_eq!(out.torque, first.at(0).unwrap());
    assert!(out.replan && out.replan_start == ne);
    // A plan in force, none pending; the re-plan asked for is outstanding.
    assert!(rig.control.has_plan() && rig.control.awaiting_plan());

    // The re-plan from sample 0 starts from the state the first plan predicts at N_e.
    let predicted = rig.mpc.predicted_state_from(0, &x(0), ne).unwrap();
    let (_, second) = rig.plan(0, &x(0), ne);
    assert_eq!(second.start(), ne);
    assert_eq!(rig.mpc.plan_start(), ne);
    assert_eq!(
        rig.mpc.horizon().initial_deviation,
        predicted - rig.nominal(ne)
    );

    // Handed over at once, it waits for its start: samples 1 .. N_e still read the first plan.
    let out = rig.period(1, Some(&x(1)), Some(second));
    assert_eq!(out.torque, first.at(1).unwrap());
    assert!(!out.replan);
    // Handed back: no re-plan outstanding, the second plan pending.
    assert!(rig.control.has_plan() && !rig.control.awaiting_plan());
    for i in 2..ne {
        let out = rig.period(i, Some(&x(i)), None);
        assert_eq!(
            (out.source, out.torque),
            (StepSource::Planned, first.at(i).unwrap())
        );
    }
    let out = rig.period(ne, Some(&x(ne)), None);
    assert_eq!(
        (out.source, out.torque),
        (StepSource::Replanned, second.at(ne).unwrap())
    );
    assert!(out.replan && out.replan_start == 2 * ne);
    assert_eq!(rig.control.counters.deadline_misses, 0);

    // The re-plan asked for at N_e never comes: at 2 N_e it is a miss, and the second plan,
    // shifted, stays in force while it covers the samples.
    let end = ne + np10::NP;
    for i in ne + 1..end {
        let out = rig.period(i, Some(&x(i)), None);
        assert_eq!(
            (out.source, out.torque),
            (StepSource::Planned, second.at(i).unwrap()),
            "{i}"
        );
        assert!(!out.replan, "a re-plan is still running");
    }
    assert_eq!(rig.control.counters.deadline_misses, 1);
    // Past its end: the WBC, counted as fallback steps.
    let out = rig.period(end, Some(&x(end)), None);
    assert_eq!(out.source, StepSource::Fallback);
    assert_eq!(rig.control.counters.fallback_steps, 1);
    assert!(out.torque.iter().all(|t| t.is_finite()));
}

#[test]
fn a_rejected_sample_starts_no_re_plan_and_holds_the_plan() {
    let mut rig = PaperLoop::new();
    let ne = rig.ne;
    let x0 = rig.nominal(0);
    let (_, first) = rig.plan(0, &x0, 0);
    // Sample 0 is NaN: rejected, the first plan's torque (made from a good sample) is sent,
    // and no re-plan starts from it.
    let mut bad = x0;
    bad[3] = f64::NAN;
    let out = rig.period(0, Some(&bad), Some(first));
    assert!(matches!(out.source, StepSource::Rejected(_)));
    assert_eq!(out.torque, first.at(0).unwrap());
    assert!(!out.replan);
    // Missing at 1: the same.
    let out = rig.period(1, None, None);
    assert!(matches!(out.source, StepSource::Rejected(_)) && !out.replan);
    // A good sample at 2 starts the re-plan (late, so it takes effect at 2 + N_e).
    let x2 = rig.nominal(2);
    let out = rig.period(2, Some(&x2), None);
    assert_eq!(out.source, StepSource::Planned);
    assert!(out.replan && out.replan_start == 2 + ne);
    assert_eq!(rig.control.safety_counters().rejected_samples, 2);
    let torque: [f64; np10::NA] = out.torque.into();
    assert!(torque.iter().all(|t| t.is_finite()));
}

#[test]
fn a_late_plan_is_read_from_its_start_and_a_failed_one_hands_over_to_the_wbc() {
    let mut rig = PaperLoop::new();
    let ne = rig.ne;
    let stages = rig.stages.clone();
    let x = |i: usize| nominal_state(&stages, i) + perturbation(1e-3);

    let (_, first) = rig.plan(0, &x(0), 0);
    let out = rig.period(0, Some(&x(0)), Some(first));
    assert!(out.replan);
    // The re-plan from sample 0 arrives only at N_e + 2: a miss at N_e, then the late plan is
    // read at its own index, not from its first entry.
    let (_, late) = rig.plan(0, &x(0), ne);
    for i in 1..ne + 2 {
        rig.period(i, Some(&x(i)), None);
    }
    assert_eq!(rig.control.counters.deadline_misses, 1);
    let i = ne + 2;
    let out = rig.period(i, Some(&x(i)), Some(late));
    assert_eq!(
        (out.source, out.torque),
        (StepSource::Planned, late.at(i).unwrap())
    );
    assert_ne!(late.at(i), late.at(ne), "read at its offset");
    // It came back, so a re-plan starts again right away, from this sample.
    assert!(out.replan && out.replan_start == i + ne);
    // That one predicts from offset 2 of the plan in force (the late plan started at N_e).
    assert_eq!(rig.mpc.plan_start(), ne);
    let predicted = rig.mpc.predicted_state_from(i, &x(i), ne).unwrap();
    let linear = {
        // δx through stages 2 .. 2 + N_e of the late plan with its inputs.
        let mut dx = x(i) - rig.nominal(i);
        for (j, stage) in rig.mpc.horizon().stages().enumerate().skip(2).take(ne) {
            let du = rig
                .mpc
                .solution
                .fixed_rows::<{ np10::NV }>(j * np10::NV)
                .into_owned();
            dx = stage.a() * dx + stage.b() * du + stage.d;
        }
        rig.nominal(i + ne) + dx
    };
    assert!(
        (predicted - linear).amax() < 1e-12,
        "{:e}",
        (predicted - linear).amax()
    );

    // A failed plan takes over at its start: the WBC from there, counted.
    let failed = hmpc_core::mpc::realtime::TorquePlan::failed(i + ne);
    for k in i + 1..i + ne {
        let out = rig.period(k, Some(&x(k)), None);
        assert_eq!(out.source, StepSource::Planned);
    }
    let k = i + ne;
    let out = rig.period(k, Some(&x(k)), Some(failed));
    assert_eq!(out.source, StepSource::Fallback);
    assert_eq!(rig.control.counters.plans_failed, 1);
    assert_eq!(rig.control.counters.fallback_steps, 1);
}

#[test]
fn a_re_plan_that_could_not_start_is_asked_for_again_next_period() {
    let mut rig = PaperLoop::new();
    let ne = rig.ne;
    let stages = rig.stages.clone();
    let x = |i: usize| nominal_state(&stages, i);
    let (_, first) = rig.plan(0, &x(0), 0);
    let out = rig.period(0, Some(&x(0)), Some(first));
    assert!(out.replan);
    rig.control.replan_not_started();
    assert!(!rig.control.awaiting_plan());
    let out = rig.period(1, Some(&x(1)), None);
    assert!(out.replan && out.replan_start == 1 + ne);
    assert_eq!(rig.control.counters.replans_started, 1);
}

/// The sample check reads `q̇` from the second half of `[q; q̇]`: a velocity spike on any joint
/// (the last one here, whose index is farthest from a position's) is rejected by name, and a
/// position-sized value there is not.
#[test]
fn a_velocity_spike_on_the_last_joint_is_rejected_by_name() {
    let mut rig = PaperLoop::new();
    let nq = np10::NQ;
    let mut spiked = rig.nominal(0);
    spiked[2 * nq - 1] = 1e4;
    let out = rig.period(0, Some(&spiked), None);
    assert_eq!(
        out.source,
        StepSource::Rejected(hmpc_core::safety::SampleError::Velocity { joint: nq - 1 })
    );
    assert!(!out.replan);
    // The same sample without the spike is accepted (the WBC, no plan yet).
    let good = rig.nominal(0);
    let out = rig.period(0, Some(&good), None);
    assert_eq!(out.source, StepSource::Fallback);
}

/// The trigger schedule follows the plans: a first plan sets it (no re-plan is asked for
/// before that plan's start), a later one leaves it as the requests made it (a plan handed
/// back for another start than the one asked for moves nothing).
#[test]
fn the_first_plan_sets_the_re_plan_schedule_and_later_ones_keep_it() {
    let mut rig = PaperLoop::new();
    let ne = rig.ne;
    let stages = rig.stages.clone();
    let x = |i: usize| nominal_state(&stages, i);

    // A first plan made ahead for sample 2, handed over at 0: no re-plan before 2.
    let (_, first) = rig.plan(0, &x(0), 2);
    assert_eq!(first.start(), 2);
    let out = rig.period(0, Some(&x(0)), Some(first));
    assert_eq!(out.source, StepSource::Fallback);
    assert!(!out.replan, "the first plan's start sets the schedule");
    let out = rig.period(1, Some(&x(1)), None);
    assert!(!out.replan);
    let out = rig.period(2, Some(&x(2)), None);
    assert_eq!(out.source, StepSource::Replanned);
    assert!(out.replan && out.replan_start == 2 + ne);

    // The re-plan asked for at 2 + N_e hands back a plan for 2 + N_e + 2 instead: the
    // schedule stays, so the next request comes at 2 + N_e.
    let (_, other) = rig.plan(2, &x(2), 2 + ne + 2);
    let out = rig.period(3, Some(&x(3)), Some(other));
    assert!(!out.replan);
    for i in 4..2 + ne {
        assert!(!rig.period(i, Some(&x(i)), None).replan);
    }
    let out = rig.period(2 + ne, Some(&x(2 + ne)), None);
    assert_eq!(out.source, StepSource::Planned);
    assert!(out.replan, "the request at 2 + N_e");
}

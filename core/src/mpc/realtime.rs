//! Algorithm 1 on a real-time loop: a control task every period and a preemptible re-plan.
//!
//! On a microcontroller a re-plan takes longer than a control period (a Cortex-M4F needs about
//! 1.4 M instructions for one, against 1.25 M per 10 ms period at 125 M instructions/s), so it
//! cannot finish inside the period of the sample it starts from. The split:
//!
//! - the **control task** ([`ControlTask::period`], every period, highest priority) checks the
//!   sample, sends the torque of the plan in force for this sample (the WBC where no solved
//!   plan covers it), and every `N_e` samples hands the sample to the re-plan;
//! - the **re-plan** ([`plan_ahead`], lower priority, preemptible) predicts the state `N_e`
//!   samples ahead under the plan in force (the MPC's own linearised model,
//!   [`Mpc::predicted_state_from`]) and plans from there; its torques ([`TorquePlan`]) take
//!   effect at that sample, handed over whole, so the control task never reads half a plan;
//! - a plan not handed over when it is due is a **deadline miss**: the previous plan, shifted,
//!   stays in force while it covers the sample (`N_p − N_e` more samples), the WBC after.
//!
//! The host runs the same two halves one after the other (a re-plan there is instant), so the
//! host's closed loop and the firmware's differ only in arithmetic. Nothing of a rejected
//! sample reaches a plan: a re-plan starts only from an accepted one.

use super::controller::{wbc_fallback, MpcError, MpcSettings, NominalPoint, NominalSource};
use super::controller::{Mpc, StepSource};
use super::solver::{HorizonSolver, SolveSummary};
use crate::model::RobotModel;
use crate::real::{lit, Real};
use crate::safety::{Guard, SafetyCounters, SampleError};
use crate::task::TaskSet;
use crate::wbc::Wbc;
use nalgebra::SVector;

/// The torques of one plan by sample index: what a re-plan hands to the control task.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorquePlan<T, const NA: usize, const NP: usize> {
    start: usize,
    torque: [SVector<T, NA>; NP],
    solved: bool,
    /// Elastic hierarchy slack of the plan (`0` when every hierarchy constraint holds).
    pub hierarchy_slack: T,
}

impl<T: Real, const NA: usize, const NP: usize> TorquePlan<T, NA, NP> {
    /// A solved plan: `torque[j]` for sample `start + j`.
    pub fn solved(start: usize, torque: [SVector<T, NA>; NP], hierarchy_slack: T) -> Self {
        Self {
            start,
            torque,
            solved: true,
            hierarchy_slack,
        }
    }

    /// A plan from `start` on whose solve failed: it covers no sample (the WBC does).
    pub fn failed(start: usize) -> Self {
        Self {
            start,
            torque: [SVector::zeros(); NP],
            solved: false,
            hierarchy_slack: lit(0.0),
        }
    }

    /// The sample the plan takes effect at.
    pub fn start(&self) -> usize {
        self.start
    }

    /// Whether the plan's solve ended `solved`.
    pub fn is_solved(&self) -> bool {
        self.solved
    }

    /// The planned torque for sample `index` (`None` outside `start .. start + N_p` or for a
    /// failed plan).
    pub fn at(&self, index: usize) -> Option<SVector<T, NA>> {
        if !self.solved || index < self.start {
            return None;
        }
        self.torque.get(index - self.start).copied()
    }
}

/// What the control task counted since it was made.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct LoopCounters {
    /// Re-plans handed a sample.
    pub replans_started: u32,
    /// Plans handed back (solved or not).
    pub plans_received: u32,
    /// Plans whose solve did not end `solved`.
    pub plans_failed: u32,
    /// Plans not handed over by the sample they were due at.
    pub deadline_misses: u32,
    /// Periods whose torque came from the WBC (no solved plan covered the sample).
    pub fallback_steps: u32,
}

/// What one control period returns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PeriodOutput<T, const NA: usize> {
    /// The torque to send, within the limits.
    pub torque: SVector<T, NA>,
    /// Where it came from ([`StepSource::Replanned`] is the first sample of a plan).
    pub source: StepSource,
    /// Start a re-plan from this period's sample now (it takes effect at
    /// [`PeriodOutput::replan_start`]).
    pub replan: bool,
    /// The sample the requested re-plan takes effect at.
    pub replan_start: usize,
    /// Elastic hierarchy slack of the plan in force.
    pub hierarchy_slack: T,
}

/// The control-task half of a real-time MPC (see the module documentation): the plan in force,
/// the sample check and torque gate, and the WBC for samples no solved plan covers.
pub struct ControlTask<
    T: Real,
    const NQ: usize,
    const NA: usize,
    const NC: usize,
    const NX: usize,
    const NU: usize,
    const NT: usize,
    const K: usize,
    const NP: usize,
> {
    /// Settings (the same as the re-plan's [`Mpc::settings`]).
    pub settings: MpcSettings<T, NA>,
    /// The tasks (the same as the re-plan's [`Mpc::tasks`]).
    pub tasks: TaskSet<T, K>,
    /// What was counted.
    pub counters: LoopCounters,
    active: TorquePlan<T, NA, NP>,
    has_active: bool,
    pending: Option<TorquePlan<T, NA, NP>>,
    awaiting: Option<usize>,
    next_trigger: usize,
    /// The trigger before the last one (restored when a requested re-plan could not start).
    previous_trigger: usize,
    guard: Guard<T, NQ, NA>,
    wbc: Wbc<T, NQ, NA, NC, K>,
    point: NominalPoint<T, NX, NU, NT>,
}

impl<
        T: Real,
        const NQ: usize,
        const NA: usize,
        const NC: usize,
        const NX: usize,
        const NU: usize,
        const NT: usize,
        const K: usize,
        const NP: usize,
    > ControlTask<T, NQ, NA, NC, NX, NU, NT, K, NP>
{
    /// A control task with no plan yet: hand it the first one with the first period.
    pub fn new(settings: MpcSettings<T, NA>, tasks: TaskSet<T, K>) -> Self {
        Self {
            settings,
            tasks,
            counters: LoopCounters::default(),
            active: TorquePlan::failed(0),
            has_active: false,
            pending: None,
            awaiting: None,
            next_trigger: 0,
            previous_trigger: 0,
            guard: Guard::new(),
            wbc: Wbc::new(),
            point: NominalPoint::zeros(),
        }
    }

    /// What the safety layer counted.
    pub fn safety_counters(&self) -> SafetyCounters {
        self.guard.counters
    }

    /// The safe output of a period without a usable sample: the last command sent.
    pub fn safe_output(&self) -> SVector<T, NA> {
        self.guard.safe_output()
    }

    /// Whether a plan was handed over (in force or pending).
    pub fn has_plan(&self) -> bool {
        self.has_active || self.pending.is_some()
    }

    /// The re-plan [`Self::period`] asked for could not start (e.g. an RTIC software task whose
    /// previous run has handed its plan over but not yet returned): forget the request, so the
    /// next period with an accepted sample asks again.
    pub fn replan_not_started(&mut self) {
        if self.awaiting.take().is_some() {
            self.next_trigger = self.previous_trigger;
            self.counters.replans_started = self.counters.replans_started.saturating_sub(1);
        }
    }

    /// Whether a re-plan was handed a sample and has not handed its plan back.
    pub fn awaiting_plan(&self) -> bool {
        self.awaiting.is_some()
    }

    /// Control period `index`: `sample` is the measured `[q; q̇]` (`None`: it did not arrive),
    /// `handed_over` a plan the re-plan finished since the last period. Errors only for a
    /// sensor fault (too many rejected samples in a row), a failed WBC or a missing nominal
    /// point; every torque returned is finite and within the limits.
    pub fn period<Model, Source>(
        &mut self,
        model: &Model,
        nominal: &Source,
        index: usize,
        sample: Option<&SVector<T, NX>>,
        handed_over: Option<TorquePlan<T, NA, NP>>,
    ) -> Result<PeriodOutput<T, NA>, MpcError>
    where
        Model: RobotModel<NQ, NA, NC>,
        Source: NominalSource<T, NX, NU, NT>,
    {
        self.settings.check(NP).map_err(MpcError::Settings)?;
        if let Some(plan) = handed_over {
            self.receive(plan);
        }
        if let Some(plan) = self.pending.filter(|p| p.start() <= index) {
            self.active = plan;
            self.has_active = true;
            self.pending = None;
        }
        if self.awaiting == Some(index) {
            self.counters.deadline_misses = self.counters.deadline_misses.saturating_add(1);
        }
        let limit = self.settings.torque_limit;
        let slack = if self.has_active {
            self.active.hierarchy_slack
        } else {
            lit(0.0)
        };
        let verdict = match sample {
            None => {
                self.guard.reject();
                Err(SampleError::Missing)
            }
            Some(x) => {
                let q = SVector::<T, NQ>::from_fn(|j, _| x[j]);
                let qd = SVector::<T, NQ>::from_fn(|j, _| x[NQ + j]);
                let dt = self.settings.linearisation.dt;
                self.guard.check(model, &self.settings.safety, dt, &q, &qd)
            }
        };
        let planned = self.active.at(index).filter(|_| self.has_active);
        let (torque, source) = match (verdict, sample) {
            (Ok(()), Some(x)) => match planned {
                Some(torque) if index == self.active.start() => (torque, StepSource::Replanned),
                Some(torque) => (torque, StepSource::Planned),
                None => {
                    self.counters.fallback_steps = self.counters.fallback_steps.saturating_add(1);
                    (
                        self.fallback(model, nominal, index, x)?,
                        StepSource::Fallback,
                    )
                }
            },
            (verdict, _) => {
                let reason = verdict.err().unwrap_or(SampleError::Missing);
                if self.guard.faulted(&self.settings.safety) {
                    return Err(MpcError::SensorFault(reason));
                }
                // A plan made from good samples still covers this one; else hold.
                let torque = planned.unwrap_or_else(|| self.guard.safe_output());
                (torque, StepSource::Rejected(reason))
            }
        };
        let torque = self.guard.output(&torque, limit.as_ref());
        let accepted = !matches!(source, StepSource::Rejected(_));
        let replan = accepted && self.awaiting.is_none() && index >= self.next_trigger;
        let ne = self.settings.execution_steps;
        let replan_start = index.saturating_add(ne);
        if replan {
            self.awaiting = Some(replan_start);
            self.previous_trigger = self.next_trigger;
            self.next_trigger = replan_start;
            self.counters.replans_started = self.counters.replans_started.saturating_add(1);
        }
        Ok(PeriodOutput {
            torque,
            source,
            replan,
            replan_start,
            hierarchy_slack: slack,
        })
    }

    /// Takes a plan from the re-plan (in force from its start on; a failed one hands the
    /// samples from its start to the WBC).
    fn receive(&mut self, plan: TorquePlan<T, NA, NP>) {
        self.counters.plans_received = self.counters.plans_received.saturating_add(1);
        if !plan.is_solved() {
            self.counters.plans_failed = self.counters.plans_failed.saturating_add(1);
        }
        // One re-plan is outstanding at a time: whatever it planned for, it is back.
        self.awaiting = None;
        // A first plan sets the trigger schedule: the next re-plan starts from its start.
        if !self.has_active && self.pending.is_none() {
            self.next_trigger = plan.start();
        }
        self.pending = Some(plan);
    }

    /// WBC at `state`, tracking the nominal's task references at `index`.
    fn fallback<Model, Source>(
        &mut self,
        model: &Model,
        nominal: &Source,
        index: usize,
        state: &SVector<T, NX>,
    ) -> Result<SVector<T, NA>, MpcError>
    where
        Model: RobotModel<NQ, NA, NC>,
        Source: NominalSource<T, NX, NU, NT>,
    {
        wbc_fallback(
            &mut self.wbc,
            &mut self.point,
            model,
            nominal,
            &self.tasks,
            &self.settings,
            index,
            state,
        )
    }
}

/// The re-plan half (see the module documentation): from the accepted sample `state` at
/// sample `index`, the plan that takes effect `lead` samples later, starting from the state the
/// plan in force predicts there (the measured one when there is no solved plan to predict with,
/// e.g. the first plan, made with `lead = 0`). Errors leave a [`TorquePlan::failed`] to hand
/// over instead.
#[allow(clippy::too_many_arguments)]
pub fn plan_ahead<
    Model,
    Source,
    Solver,
    T: Real,
    const NQ: usize,
    const NA: usize,
    const NC: usize,
    const NX: usize,
    const NU: usize,
    const NV: usize,
    const NE: usize,
    const NT: usize,
    const K: usize,
    const NP: usize,
    const NZ: usize,
    const NEQ: usize,
    const NG: usize,
    const NH: usize,
    const NRH: usize,
    const NQL: usize,
    const NZP: usize,
    const NGR: usize,
>(
    mpc: &mut Mpc<T, NQ, NA, NC, NX, NU, NV, NE, NT, K, NP, NZ, NEQ, NG, NH, NRH, NQL, NZP, NGR>,
    model: &Model,
    nominal: &Source,
    solver: &mut Solver,
    index: usize,
    state: &SVector<T, NX>,
    lead: usize,
) -> (Result<SolveSummary<T>, MpcError>, TorquePlan<T, NA, NP>)
where
    Model: RobotModel<NQ, NA, NC>,
    Source: NominalSource<T, NX, NU, NT>,
    Solver: HorizonSolver<T, NZ, NEQ, NG, NH, NRH, NQL>,
{
    let start = index.saturating_add(lead);
    let from = mpc
        .predicted_state_from(index, state, lead)
        .unwrap_or(*state);
    match mpc.plan(model, nominal, solver, start, &from) {
        Ok(summary) => (Ok(summary), mpc.torque_plan()),
        Err(e) => (Err(e), TorquePlan::failed(start)),
    }
}

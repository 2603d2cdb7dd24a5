//! The receding-horizon controller (Algorithm 1) and its step API.
//!
//! Every `N_e` control samples the controller re-plans from the state it is given (the
//! measured plant state in closed loop; the QCQP's own prediction in the paper's open-loop
//! mode): it linearises the `N_p` stages along the nominal, condenses, solves, and then
//! applies the planned torques `Γ^d_{k+j} + δΓ*_j` for `j < N_e`. The previous solution,
//! shifted by the samples that passed, is the warm start and the linearisation point of the
//! hierarchy constraints. A solve that does not end `solved` is reported and the WBC command
//! at the given state is used for the steps of that window instead (counted by the caller
//! from [`StepSource::Fallback`]).
//!
//! Const parameters: robot `NQ, NA, NC`, `NX = 2NQ`, `NU = NA + NC`; stage input `NV` and
//! equality rows `NE` per stage (`NV = NU, NE = NC` keeps `F_c` as variables, `NV = NA, NE = 0`
//! eliminates it); `NT` stacked task rows and `K` tasks; horizon `NP`; condensed sizes
//! `NZ = NP·NV + 1`, `NEQ = NP·NE`, `NG` (velocity-limit rows), `NH` hierarchy constraints of
//! rank `NRH`, `NQL = NH·NRH`. [`crate::mpc::scorpio`] has the aliases for the paper's robot.

use super::condense::{
    condense, infinity, prepare_condense, CondenseError, CondenseSettings, CondenseWorkspace,
    HierarchyMode, Horizon, HorizonQcqp,
};
use super::realtime::TorquePlan;
use super::solver::{HorizonSolver, SolveSummary};
use super::stage::{Stage, StageError};
use super::tasks::{stack_rows, StackError};
use crate::linearise::{
    linearise_stage, linearise_terminal, LinearisationError, LinearisationSettings,
    StackedReference, StageLinearisation, TaskGeometry, TaskRow, TerminalLinearisation,
};
use crate::model::RobotModel;
use crate::qcqp::{DataError, Status};
use crate::real::{all_finite, lit, Real};
use crate::real::{is_finite, is_nonnegative, is_positive};
use crate::safety::{Guard, SafetyCounters, SafetySettings, SampleError};
use crate::task::{TaskReference, TaskSet, MAX_TASK_DIM};
use crate::wbc::{Wbc, WbcError, WbcSettings};
use core::mem::MaybeUninit;
use core::ptr::addr_of_mut;
use nalgebra::SVector;

/// The nominal at one control sample: state `x^d`, input `u^d = [Γ^d; F^d_c]` and the
/// stacked task reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NominalPoint<T, const NX: usize, const NU: usize, const NT: usize> {
    /// `x^d = [q^d; q̇^d]`.
    pub state: SVector<T, NX>,
    /// `u^d = [Γ^d; F^d_c]`.
    pub input: SVector<T, NU>,
    /// Task references at this sample.
    pub reference: StackedReference<T, NT>,
}

impl<T: Real, const NX: usize, const NU: usize, const NT: usize> NominalPoint<T, NX, NU, NT> {
    /// All zeros.
    pub fn zeros() -> Self {
        Self {
            state: SVector::zeros(),
            input: SVector::zeros(),
            reference: StackedReference::zeros(),
        }
    }
}

/// Where the controller reads the nominal (IK states, WBC inputs, task references).
pub trait NominalSource<T, const NX: usize, const NU: usize, const NT: usize> {
    /// The nominal at control sample `index`. Past the end of the trajectory an
    /// implementation holds the final task point (at rest): the horizon then still has
    /// `N_p` stages when `N` is not a multiple of `N_e`.
    fn point(&self, index: usize, out: &mut NominalPoint<T, NX, NU, NT>) -> bool;
}

/// Settings of the MPC of a robot with `NA` actuated joints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MpcSettings<T, const NA: usize> {
    /// Linearisation (`Δt`, Baumgarte rate, cost form, task weight); the task rows come from
    /// the controller's task set.
    pub linearisation: LinearisationSettings<T>,
    /// Condensed QCQP (regularisation, terminal weight, hierarchy mode and margin, limits).
    pub condense: CondenseSettings<T>,
    /// Diagonal `W_c` on the constraint force.
    pub force_weight: T,
    /// Execution horizon `N_e` (re-plan every `N_e` samples, ≥ 1, ≤ `N_p`).
    pub execution_steps: usize,
    /// Torque limit of each actuated joint, `|Γ_j| ≤ limit_j` (bounds on `δΓ`; an infinite
    /// entry leaves that joint free), if any.
    pub torque_limit: Option<SVector<T, NA>>,
    /// WBC used for the nominal-free fallback.
    pub wbc: WbcSettings<T>,
    /// Plausibility bounds of a measured state ([`crate::safety`]).
    pub safety: SafetySettings<T>,
}

/// A setting out of range, by name (what [`MpcSettings::check`] reports).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum SettingsError {
    /// A scalar setting, by its path (`"linearisation.dt"`, `"condense.terminal_weight"`, …).
    Named(&'static str),
    /// `torque_limit[index]` is not positive (or is NaN).
    TorqueLimit {
        /// Index into the actuated joints.
        index: usize,
    },
}

impl<T: Real, const NA: usize> MpcSettings<T, NA> {
    /// The first setting out of range: `dt`, the rates, weights and penalties, `N_e`, each
    /// `torque_limit[i]`, the WBC's dampings and the safety bounds.
    pub fn check(&self, horizon: usize) -> Result<(), SettingsError> {
        let named = |ok: bool, name: &'static str| {
            if ok {
                Ok(())
            } else {
                Err(SettingsError::Named(name))
            }
        };
        let finite_nonnegative = |x: T| is_nonnegative(x) && is_finite(x);
        let lin = &self.linearisation;
        named(is_positive(lin.dt) && is_finite(lin.dt), "linearisation.dt")?;
        named(finite_nonnegative(lin.baumgarte), "linearisation.baumgarte")?;
        let c = &self.condense;
        named(
            is_positive(c.input_regularisation) && is_finite(c.input_regularisation),
            "condense.input_regularisation",
        )?;
        named(
            finite_nonnegative(c.terminal_weight),
            "condense.terminal_weight",
        )?;
        named(
            finite_nonnegative(c.hierarchy_margin),
            "condense.hierarchy_margin",
        )?;
        named(
            finite_nonnegative(c.velocity_increment_weight),
            "condense.velocity_increment_weight",
        )?;
        if let HierarchyMode::Elastic { penalty } = c.hierarchy {
            named(
                is_positive(penalty) && is_finite(penalty),
                "condense.hierarchy",
            )?;
        }
        if let Some(v) = c.velocity_limit {
            named(is_positive(v), "condense.velocity_limit")?;
        }
        named(finite_nonnegative(self.force_weight), "force_weight")?;
        named(
            self.execution_steps >= 1 && self.execution_steps <= horizon,
            "execution_steps",
        )?;
        if let Some(limit) = &self.torque_limit {
            for (index, l) in limit.iter().enumerate() {
                if !is_positive(*l) {
                    return Err(SettingsError::TorqueLimit { index });
                }
            }
        }
        let w = &self.wbc;
        named(
            finite_nonnegative(w.top_task_damping),
            "wbc.top_task_damping",
        )?;
        named(
            finite_nonnegative(w.lower_task_damping),
            "wbc.lower_task_damping",
        )?;
        named(finite_nonnegative(w.joint_damping), "wbc.joint_damping")?;
        self.safety.check().map_err(SettingsError::Named)
    }
}

/// Why a step failed outright (a failed solve is not an error: it falls back to WBC).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum MpcError {
    /// The nominal source had no point for this sample.
    Nominal {
        /// The sample index asked for.
        index: usize,
    },
    /// The state given to [`Mpc::build`] or [`Mpc::plan`] held a NaN or an infinity
    /// ([`Mpc::step`] rejects such a sample instead: [`StepSource::Rejected`]).
    NonFiniteState,
    /// Linearisation along the nominal failed.
    Linearisation(LinearisationError),
    /// A stage could not be formed.
    Stage(StageError),
    /// The QCQP could not be condensed.
    Condense(CondenseError),
    /// The solver rejected the problem data.
    Data(DataError),
    /// The solve failed and the WBC fallback failed too.
    Fallback(WbcError),
    /// The task set does not have the layout's stacked rows (`NT`).
    Tasks(StackError),
    /// A setting is out of range (checked before anything is changed).
    Settings(SettingsError),
    /// More samples in a row were rejected than [`SafetySettings::max_consecutive_rejections`]
    /// allows; the last reason. [`Mpc::safe_output`] still holds the last good command.
    SensorFault(SampleError),
}

impl From<LinearisationError> for MpcError {
    fn from(e: LinearisationError) -> Self {
        Self::Linearisation(e)
    }
}
impl From<StageError> for MpcError {
    fn from(e: StageError) -> Self {
        Self::Stage(e)
    }
}
impl From<CondenseError> for MpcError {
    fn from(e: CondenseError) -> Self {
        Self::Condense(e)
    }
}
impl From<DataError> for MpcError {
    fn from(e: DataError) -> Self {
        Self::Data(e)
    }
}

/// Where a step's torque came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum StepSource {
    /// A new plan was solved at this step; its first input.
    Replanned,
    /// A later input of the current plan.
    Planned,
    /// The plan's solve did not end `solved`: WBC at the given state.
    Fallback,
    /// The measured sample was rejected (or missing): the safe output, the last good command
    /// ([`crate::safety`]). Nothing of the sample reached the plan.
    Rejected(SampleError),
}

/// What one control step returns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutput<T, const NA: usize> {
    /// Torque command `Γ` for this sample.
    pub torque: SVector<T, NA>,
    /// Where it came from.
    pub source: StepSource,
    /// The solve of this step's plan (`Some` only when the step re-planned).
    pub solve: Option<SolveSummary<T>>,
    /// Elastic hierarchy slack of the current plan in m² (`0` when every hierarchy constraint
    /// holds).
    pub hierarchy_slack: T,
}

/// The MPC controller: settings, every buffer, and the current plan. Caller-owned (on a
/// microcontroller keep it in a `static`).
pub struct Mpc<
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
> {
    /// Settings (may be changed between steps).
    pub settings: MpcSettings<T, NA>,
    /// The tasks, highest priority first: the one definition of their frames, axes, gains
    /// and weights, which the linearisation's stacked rows, the hierarchy constraints and the
    /// WBC fallback all read (may be changed between steps).
    pub tasks: TaskSet<T, K>,
    /// The horizon in stage form of the last plan (read-only: re-plans reuse its stages and
    /// their condensed matrices, so an edit would reach the QCQP only in part).
    horizon: Horizon<T, NQ, NX, NV, NE, NT, NC, NP>,
    /// The condensed QCQP of the last plan.
    pub qcqp: HorizonQcqp<T, NZ, NEQ, NG, NH, NRH, NQL>,
    /// The last plan's solution `z*`.
    pub solution: SVector<T, NZ>,
    warm: SVector<T, NZ>,
    condense_ws: CondenseWorkspace<T, NX, NZ, NT, NC, NP, NEQ, NG, NV, NZP, NGR>,
    stage_lin: StageLinearisation<T, NQ, NX, NU, NC, NT>,
    current: NominalPoint<T, NX, NU, NT>,
    next: NominalPoint<T, NX, NU, NT>,
    nominal_states: [SVector<T, NX>; NP],
    nominal_initial: SVector<T, NX>,
    nominal_torque: [SVector<T, NA>; NP],
    plan_start: usize,
    plan_valid: bool,
    plan_solved: bool,
    has_solution: bool,
    /// Sample index [`Self::solution`] starts at (the last *solved* plan's; later plans that did
    /// not solve move `plan_start`, not this).
    solution_start: usize,
    /// Stages of the horizon starting at `cache_start` are valid for `cache_settings`.
    cache_valid: bool,
    cache_start: usize,
    cache_settings: MpcSettings<T, NA>,
    /// The stacked task rows the cached stages were linearised with.
    cache_rows: [TaskRow<T>; NT],
    /// What [`Self::condensed_stages`] reports.
    condensed_stages: usize,
    /// The sample check and torque gate.
    guard: Guard<T, NQ, NA>,
}

impl<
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
    > Mpc<T, NQ, NA, NC, NX, NU, NV, NE, NT, K, NP, NZ, NEQ, NG, NH, NRH, NQL, NZP, NGR>
{
    /// Compile-time checks of the const parameters (see the module docs).
    #[inline(always)]
    fn check_dimensions() {
        const { assert!(NX == 2 * NQ, "NX must be 2 NQ") };
        const { assert!(NU == NA + NC, "NU must be NA + NC") };
        const { assert!(NZ == NP * NV + 1, "NZ must be NP NV + 1") };
        const { assert!(NEQ == NP * NE, "NEQ must be NP NE") };
        const { assert!(NQL == NH * NRH, "NQL must be NH NRH") };
        const {
            assert!(
                (NV == NU && NE == NC) || (NV == NA && NE == 0),
                "stage form: (NV, NE) = (NA + NC, NC) or (NA, 0)"
            )
        };
    }

    /// A controller with zeroed buffers and no plan. On a small stack, construct it in a
    /// `static` with [`Self::init_in`] rather than by value.
    pub fn new(settings: MpcSettings<T, NA>, tasks: TaskSet<T, K>) -> Self {
        Self::check_dimensions();
        Self {
            settings,
            tasks,
            horizon: Horizon::zeros(),
            qcqp: HorizonQcqp::zeros(),
            solution: SVector::zeros(),
            warm: SVector::zeros(),
            condense_ws: CondenseWorkspace::new(),
            stage_lin: StageLinearisation::zeros(),
            current: NominalPoint::zeros(),
            next: NominalPoint::zeros(),
            nominal_states: [SVector::zeros(); NP],
            nominal_initial: SVector::zeros(),
            nominal_torque: [SVector::zeros(); NP],
            plan_start: 0,
            plan_valid: false,
            plan_solved: false,
            has_solution: false,
            solution_start: 0,
            cache_valid: false,
            cache_start: 0,
            cache_settings: settings,
            cache_rows: [TaskRow::zeros(); NT],
            condensed_stages: 0,
            guard: Guard::new(),
        }
    }

    /// [`Self::new`] after checking `settings` ([`MpcSettings::check`]): the error names the
    /// first bad setting. (`step` checks them again, since they may change between steps.)
    pub fn try_new(
        settings: MpcSettings<T, NA>,
        tasks: TaskSet<T, K>,
    ) -> Result<Self, SettingsError> {
        settings.check(NP)?;
        Ok(Self::new(settings, tasks))
    }

    /// [`Self::init_in`] after checking `settings` ([`MpcSettings::check`]).
    pub fn try_init_in(
        slot: &mut MaybeUninit<Self>,
        settings: MpcSettings<T, NA>,
        tasks: TaskSet<T, K>,
    ) -> Result<&mut Self, SettingsError> {
        settings.check(NP)?;
        Ok(Self::init_in(slot, settings, tasks))
    }

    /// Builds the controller directly in `slot` (e.g. a `static`), field by field, and returns
    /// it: the same controller as [`Self::new`], but never as a whole on the stack (`new`
    /// returns tens of kilobytes by value, which a microcontroller's stack may not hold).
    #[inline(never)]
    pub fn init_in(
        slot: &mut MaybeUninit<Self>,
        settings: MpcSettings<T, NA>,
        tasks: TaskSet<T, K>,
    ) -> &mut Self {
        Self::check_dimensions();
        let p = slot.as_mut_ptr();
        // SAFETY: `p` points to `slot`, exclusively borrowed and large enough for `Self`;
        // every field (and every field of `horizon`) is written exactly once below before the
        // reference is formed; the exhaustive pattern at the end keeps the list complete.
        unsafe {
            addr_of_mut!((*p).settings).write(settings);
            addr_of_mut!((*p).tasks).write(tasks);
            // `Horizon::zeros` would build its stage arrays on the stack: fill them stage by stage.
            let horizon = addr_of_mut!((*p).horizon);
            let stages = addr_of_mut!((*horizon).stages).cast::<Stage<T, NQ, NX, NV, NE, NT, NC>>();
            let geometry = addr_of_mut!((*horizon).geometry).cast::<TaskGeometry<T, NT, NQ>>();
            for i in 0..NP {
                emplace(stages.add(i), Stage::zeros);
                emplace(geometry.add(i), TaskGeometry::zeros);
            }
            emplace(
                addr_of_mut!((*horizon).terminal),
                TerminalLinearisation::zeros,
            );
            addr_of_mut!((*horizon).first).write(0);
            addr_of_mut!((*horizon).input_lower).write([SVector::zeros(); NP]);
            addr_of_mut!((*horizon).input_upper).write([SVector::zeros(); NP]);
            addr_of_mut!((*horizon).nominal_velocity).write([SVector::zeros(); NP]);
            addr_of_mut!((*horizon).initial_deviation).write(SVector::zeros());
            emplace(addr_of_mut!((*p).qcqp), HorizonQcqp::zeros);
            addr_of_mut!((*p).solution).write(SVector::zeros());
            addr_of_mut!((*p).warm).write(SVector::zeros());
            emplace(addr_of_mut!((*p).condense_ws), CondenseWorkspace::new);
            emplace(addr_of_mut!((*p).stage_lin), StageLinearisation::zeros);
            addr_of_mut!((*p).current).write(NominalPoint::zeros());
            addr_of_mut!((*p).next).write(NominalPoint::zeros());
            addr_of_mut!((*p).nominal_states).write([SVector::zeros(); NP]);
            addr_of_mut!((*p).nominal_initial).write(SVector::zeros());
            addr_of_mut!((*p).nominal_torque).write([SVector::zeros(); NP]);
            addr_of_mut!((*p).plan_start).write(0);
            addr_of_mut!((*p).plan_valid).write(false);
            addr_of_mut!((*p).plan_solved).write(false);
            addr_of_mut!((*p).has_solution).write(false);
            addr_of_mut!((*p).solution_start).write(0);
            addr_of_mut!((*p).cache_valid).write(false);
            addr_of_mut!((*p).cache_start).write(0);
            addr_of_mut!((*p).cache_settings).write(settings);
            addr_of_mut!((*p).cache_rows).write([TaskRow::zeros(); NT]);
            addr_of_mut!((*p).condensed_stages).write(0);
            addr_of_mut!((*p).guard).write(Guard::new());
            let mpc = &mut *p;
            // Exhaustive patterns: adding a field to `Mpc` or `Horizon` fails to compile here
            // until it is initialised above.
            let Self {
                settings: _,
                tasks: _,
                horizon:
                    Horizon {
                        stages: _,
                        first: _,
                        geometry: _,
                        terminal: _,
                        input_lower: _,
                        input_upper: _,
                        nominal_velocity: _,
                        initial_deviation: _,
                    },
                qcqp: _,
                solution: _,
                warm: _,
                condense_ws: _,
                stage_lin: _,
                current: _,
                next: _,
                nominal_states: _,
                nominal_initial: _,
                nominal_torque: _,
                plan_start: _,
                plan_valid: _,
                plan_solved: _,
                has_solution: _,
                solution_start: _,
                cache_valid: _,
                cache_start: _,
                cache_settings: _,
                cache_rows: _,
                condensed_stages: _,
                guard: _,
            } = mpc;
            mpc
        }
    }

    /// The horizon in stage form of the last plan.
    pub fn horizon(&self) -> &Horizon<T, NQ, NX, NV, NE, NT, NC, NP> {
        &self.horizon
    }

    /// Forgets the plan and the warm start (e.g. before a new run).
    pub fn reset(&mut self) {
        self.invalidate();
        self.guard.reset();
    }

    /// Forgets the plan, the stage cache and the warm start, keeping the guard.
    fn invalidate(&mut self) {
        self.plan_valid = false;
        self.plan_solved = false;
        self.has_solution = false;
        self.cache_valid = false;
        self.solution.fill(lit(0.0));
        self.warm.fill(lit(0.0));
    }

    /// The safe output of a period without a usable sample: the last command sent
    /// ([`crate::safety`]).
    pub fn safe_output(&self) -> SVector<T, NA> {
        self.guard.safe_output()
    }

    /// What the safety layer counted since the last [`Self::reset`].
    pub fn safety_counters(&self) -> SafetyCounters {
        self.guard.counters
    }

    /// Sample `index` did not arrive: the safe output, counted as a rejected sample (a sensor
    /// fault after too many in a row).
    pub fn missing_sample(&mut self, index: usize) -> Result<StepOutput<T, NA>, MpcError> {
        self.guard.reject();
        self.rejected(index, SampleError::Missing)
    }

    /// The output of a period whose sample was rejected: the current plan's input for `index`
    /// when the solved plan covers it (it was planned from good samples), else the last
    /// command sent; clamped to the limits.
    fn rejected(
        &mut self,
        index: usize,
        reason: SampleError,
    ) -> Result<StepOutput<T, NA>, MpcError> {
        if self.guard.faulted(&self.settings.safety) {
            return Err(MpcError::SensorFault(reason));
        }
        let mut torque = self.guard.safe_output();
        if self.plan_valid && self.plan_solved && index >= self.plan_start {
            let j = index - self.plan_start;
            if let Some(nominal) = self.nominal_torque.get(j) {
                torque = *nominal;
                for a in 0..NA.min(NV) {
                    torque[a] += self.solution[j * NV + a];
                }
            }
        }
        let limit = self.settings.torque_limit;
        let torque = self.guard.output(&torque, limit.as_ref());
        Ok(StepOutput {
            torque,
            source: StepSource::Rejected(reason),
            solve: None,
            hierarchy_slack: lit(0.0),
        })
    }

    /// One control step at sample `index` from state `state = [q; q̇]`: re-plans when `N_e`
    /// samples have passed since the last plan (or there is none), then returns the torque.
    pub fn step<Model, Source, Solver>(
        &mut self,
        model: &Model,
        nominal: &Source,
        solver: &mut Solver,
        index: usize,
        state: &SVector<T, NX>,
    ) -> Result<StepOutput<T, NA>, MpcError>
    where
        Model: RobotModel<NQ, NA, NC>,
        Source: NominalSource<T, NX, NU, NT>,
        Solver: HorizonSolver<T, NZ, NEQ, NG, NH, NRH, NQL>,
    {
        self.settings.check(NP).map_err(MpcError::Settings)?;
        let ne = self.settings.execution_steps;
        // The sample first: a rejected one never reaches the plan, the warm start or the
        // linearisation point.
        let q = SVector::<T, NQ>::from_fn(|j, _| state[j]);
        let qd = SVector::<T, NQ>::from_fn(|j, _| state[NQ + j]);
        if let Err(reason) = self.guard.check(
            model,
            &self.settings.safety,
            self.settings.linearisation.dt,
            &q,
            &qd,
        ) {
            return self.rejected(index, reason);
        }
        let due = !self.plan_valid
            || index < self.plan_start
            || index >= self.plan_start.saturating_add(ne);
        let mut solve = None;
        if due {
            let summary = self.plan(model, nominal, solver, index, state)?;
            solve = Some(summary);
        }
        let slack = if self.plan_solved {
            self.plan_slack()
        } else {
            lit(0.0)
        };
        let limit = self.settings.torque_limit;
        if !self.plan_solved {
            let torque = self.fallback(model, nominal, index, state)?;
            let torque = self.guard.output(&torque, limit.as_ref());
            return Ok(StepOutput {
                torque,
                source: StepSource::Fallback,
                solve,
                hierarchy_slack: slack,
            });
        }
        let j = index - self.plan_start;
        let mut torque = self
            .nominal_torque
            .get(j)
            .copied()
            .unwrap_or_else(SVector::zeros);
        for a in 0..NA {
            torque[a] += self.solution[j * NV + a];
        }
        // Within the limits up to the solver's tolerance; the gate makes it exact.
        let torque = self.guard.output(&torque, limit.as_ref());
        Ok(StepOutput {
            torque,
            source: if due {
                StepSource::Replanned
            } else {
                StepSource::Planned
            },
            solve,
            hierarchy_slack: slack,
        })
    }

    /// Builds and solves the plan starting at sample `index` from `state` (what
    /// [`Self::step`] calls when a plan is due). Returns the solve summary; the plan is used
    /// only if the status is `Solved`.
    ///
    /// A plan less than `N_p` samples after the last one keeps that one's linearised stages
    /// (they depend only on the nominal and the linearisation settings): call
    /// [`Self::reset`] after changing what `nominal` returns for a sample.
    pub fn plan<Model, Source, Solver>(
        &mut self,
        model: &Model,
        nominal: &Source,
        solver: &mut Solver,
        index: usize,
        state: &SVector<T, NX>,
    ) -> Result<SolveSummary<T>, MpcError>
    where
        Model: RobotModel<NQ, NA, NC>,
        Source: NominalSource<T, NX, NU, NT>,
        Solver: HorizonSolver<T, NZ, NEQ, NG, NH, NRH, NQL>,
    {
        self.build(model, nominal, index, state)?;
        let mut solution = SVector::<T, NZ>::zeros();
        let summary = match solver.solve(&mut self.qcqp, &self.warm, &mut solution) {
            Ok(summary) => summary,
            Err(e) => {
                self.invalidate();
                return Err(e.into());
            }
        };
        self.plan_start = index;
        self.plan_valid = true;
        self.plan_solved = summary.status == Status::Solved && all_finite(&solution);
        if self.plan_solved {
            self.solution = solution;
            self.has_solution = true;
            self.solution_start = index;
        }
        Ok(summary)
    }

    /// Linearises along the nominal from sample `index` and condenses the QCQP for initial
    /// state `state` into [`Self::qcqp`] (no solve). The warm start / hierarchy linearisation
    /// point is the previous solution shifted to `index`.
    pub fn build<Model, Source>(
        &mut self,
        model: &Model,
        nominal: &Source,
        index: usize,
        state: &SVector<T, NX>,
    ) -> Result<(), MpcError>
    where
        Model: RobotModel<NQ, NA, NC>,
        Source: NominalSource<T, NX, NU, NT>,
    {
        self.settings.check(NP).map_err(MpcError::Settings)?;
        if !all_finite(state) {
            return Err(MpcError::NonFiniteState);
        }
        // A build that fails part-way leaves no half-shifted plan: the next step re-plans.
        let built = self.build_checked(model, nominal, index, state);
        if built.is_err() {
            self.invalidate();
        }
        built
    }

    /// The preparation phase of the plan at sample `index`, before its state is known:
    /// linearises the horizon's stages along the nominal and condenses the matrices of the
    /// QCQP, which depend on the nominal only (the initial deviation and the hierarchy's
    /// linearisation point enter the vectors). A [`Self::plan`] at `index` then starts from
    /// them and only condenses its vectors and solves (a real-time iteration's split, see
    /// `docs/paper-notes.md`): what a controller does before its first sample, so that the
    /// first plan costs what a re-plan costs.
    ///
    /// For a controller with no plan in force (before its first sample, after
    /// [`Self::reset`]): a plan in force is dropped (its stages are the ones prepared over),
    /// so the next [`Self::step`] re-plans, and [`Self::predicted_state_from`] (which
    /// [`super::realtime::plan_ahead`] starts a re-plan from) has no plan to predict with.
    /// The warm start is kept.
    pub fn prepare<Model, Source>(
        &mut self,
        model: &Model,
        nominal: &Source,
        index: usize,
    ) -> Result<(), MpcError>
    where
        Model: RobotModel<NQ, NA, NC>,
        Source: NominalSource<T, NX, NU, NT>,
    {
        self.settings.check(NP).map_err(MpcError::Settings)?;
        self.plan_valid = false;
        self.plan_solved = false;
        let prepared = self
            .linearise_window(model, nominal, index)
            .and_then(|shifted| {
                prepare_condense(
                    &self.settings.condense,
                    &self.horizon,
                    shifted,
                    &mut self.condense_ws,
                )
                .map_err(MpcError::from)
            });
        match prepared {
            Ok(condensed) => {
                self.condensed_stages = condensed;
                Ok(())
            }
            Err(e) => {
                self.invalidate();
                Err(e)
            }
        }
    }

    /// Stages whose condensed matrices the last [`Self::build`] or [`Self::prepare`]
    /// computed; the others were kept from the plan or preparation before (`N_e` per
    /// re-plan, 0 for a plan after its preparation, `N_p` otherwise).
    pub fn condensed_stages(&self) -> usize {
        self.condensed_stages
    }

    fn build_checked<Model, Source>(
        &mut self,
        model: &Model,
        nominal: &Source,
        index: usize,
        state: &SVector<T, NX>,
    ) -> Result<(), MpcError>
    where
        Model: RobotModel<NQ, NA, NC>,
        Source: NominalSource<T, NX, NU, NT>,
    {
        self.shift_warm_start(index);
        if !nominal.point(index, &mut self.current) {
            return Err(MpcError::Nominal { index });
        }
        self.nominal_initial = self.current.state;
        self.horizon.initial_deviation = state - self.current.state;
        let shifted = self.linearise_window(model, nominal, index)?;
        // Input bounds (they may change between plans).
        let inf = infinity::<T>();
        for i in 0..NP {
            self.horizon.input_lower[i].fill(-inf);
            self.horizon.input_upper[i].fill(inf);
            if let Some(limit) = self.settings.torque_limit {
                for a in 0..NA.min(NV) {
                    self.horizon.input_lower[i][a] = -limit[a] - self.nominal_torque[i][a];
                    self.horizon.input_upper[i][a] = limit[a] - self.nominal_torque[i][a];
                }
            }
        }
        let settings: CondenseSettings<T> = self.settings.condense;
        self.condensed_stages = condense(
            &settings,
            &self.cache_rows,
            &self.horizon,
            &self.warm,
            shifted,
            &mut self.condense_ws,
            &mut self.qcqp,
        )?;
        Ok(())
    }

    /// Linearises the stages of the horizon starting at sample `index` (and its terminal
    /// stage) along the nominal, keeping those of the last window that overlap it: `N_e` new
    /// stages per re-plan, every stage otherwise. Returns the shift the condenser may trust
    /// (`None`: condense every stage).
    fn linearise_window<Model, Source>(
        &mut self,
        model: &Model,
        nominal: &Source,
        index: usize,
    ) -> Result<Option<usize>, MpcError>
    where
        Model: RobotModel<NQ, NA, NC>,
        Source: NominalSource<T, NX, NU, NT>,
    {
        // Stages depend only on the nominal (not on the state): keep those of the previous
        // plan that overlap this one and linearise only the new ones (`N_e` per re-plan).
        let rows = stack_rows::<T, K, NT>(&self.tasks).map_err(MpcError::Tasks)?;
        let same_model = self.cache_valid
            && self.cache_rows == rows
            && self.cache_settings.linearisation == self.settings.linearisation
            && self.cache_settings.force_weight == self.settings.force_weight;
        let mut shifted = None;
        let first_new = if same_model && index >= self.cache_start && index - self.cache_start < NP
        {
            let shift = index - self.cache_start;
            // The kept stages stay where they are (the ring advances); the small per-stage
            // arrays move to the front (a copy, not a rotation: `rotate_left` costs 4 KB of
            // code and stack buffer). The `shift` at the end are rebuilt below.
            self.horizon.advance(shift);
            self.horizon.geometry.copy_within(shift.., 0);
            self.horizon.nominal_velocity.copy_within(shift.., 0);
            self.nominal_torque.copy_within(shift.., 0);
            self.nominal_states.copy_within(shift.., 0);
            shifted = Some(shift);
            if shift == 0 {
                NP
            } else {
                NP - shift
            }
        } else {
            0
        };
        self.cache_valid = false;
        let lin = &self.settings.linearisation;
        let drop_cross = matches!(lin.cost_form, crate::linearise::CostForm::Paper);
        if first_new < NP && !nominal.point(index.saturating_add(first_new), &mut self.current) {
            return Err(MpcError::Nominal {
                index: index.saturating_add(first_new),
            });
        }
        for i in first_new..NP {
            if !nominal.point(index.saturating_add(i + 1), &mut self.next) {
                return Err(MpcError::Nominal {
                    index: index.saturating_add(i + 1),
                });
            }
            linearise_stage::<Model, T, NQ, NA, NC, NX, NU, NT>(
                model,
                &rows,
                lin,
                &self.current.state,
                &self.current.input,
                &self.next.state,
                &self.current.reference,
                &mut self.stage_lin,
            )?;
            let mut force = SVector::<T, NC>::zeros();
            for r in 0..NC {
                force[r] = self.current.input[NA + r];
            }
            let stage = self.horizon.stage_mut(i).ok_or(StageError::Dimensions)?;
            if NV == NU {
                stage.with_force_variables::<NA>(
                    // NV == NU here, so the types agree after the reinterpretation below.
                    reinterpret_lin(&self.stage_lin).ok_or(StageError::Dimensions)?,
                    &force,
                    self.settings.force_weight,
                    drop_cross,
                )?;
            } else {
                stage.with_force_eliminated::<NU>(
                    &self.stage_lin,
                    &force,
                    self.settings.force_weight,
                    drop_cross,
                )?;
            }
            if i >= 1 {
                self.horizon.geometry[i - 1] = self.stage_lin.geometry;
            }
            for a in 0..NA {
                self.nominal_torque[i][a] = self.current.input[a];
            }
            for j in 0..NQ {
                self.horizon.nominal_velocity[i][j] = self.next.state[NQ + j];
            }
            self.nominal_states[i] = self.next.state;
            core::mem::swap(&mut self.current, &mut self.next);
        }
        if first_new < NP {
            // `current` is now the nominal at index + NP.
            linearise_terminal::<Model, T, NQ, NA, NC, NX, NT>(
                model,
                &rows,
                lin,
                &self.current.state,
                &self.current.reference,
                &mut self.horizon.terminal,
            )?;
            self.horizon.geometry[NP - 1] = self.horizon.terminal.geometry;
        }
        self.cache_valid = true;
        self.cache_start = index;
        self.cache_settings = self.settings;
        self.cache_rows = rows;
        Ok(shifted)
    }

    /// The stacked rows of [`Self::tasks`] (what the linearisation and the hierarchy use).
    pub fn task_rows(&self) -> Result<[TaskRow<T>; NT], StackError> {
        stack_rows(&self.tasks)
    }

    /// Shifts the last solution to start at `index` (zeros where it has no data).
    fn shift_warm_start(&mut self, index: usize) {
        self.warm.fill(lit(0.0));
        // From the last solved plan's start: after a plan that did not solve, `plan_start` has
        // moved on but the solution has not.
        if !self.has_solution || index < self.solution_start {
            return;
        }
        let shift = index - self.solution_start;
        for i in 0..NP {
            let from = i.saturating_add(shift);
            // Past the old horizon repeat its last input.
            let src = if from < NP { from } else { NP - 1 };
            for c in 0..NV {
                self.warm[i * NV + c] = self.solution[src * NV + c];
            }
        }
        self.warm[NZ - 1] = self.solution[NZ - 1];
    }

    /// The state the last plan predicts `steps` samples after its start (linearised model,
    /// `steps ≤ N_p`), as an absolute state: what the paper's open-loop Algorithm 1 advances.
    pub fn predicted_state(&self, steps: usize) -> Option<SVector<T, NX>> {
        if !self.plan_valid {
            return None;
        }
        self.propagate(0, self.horizon.initial_deviation, steps)
    }

    /// The state at sample `index + steps` predicted from the measured `state` at sample
    /// `index` under the last solved plan's inputs (linearised model): where a re-plan that
    /// takes effect `steps` samples later starts ([`super::realtime`]). `None` without a
    /// solved plan covering `index .. index + steps`.
    pub fn predicted_state_from(
        &self,
        index: usize,
        state: &SVector<T, NX>,
        steps: usize,
    ) -> Option<SVector<T, NX>> {
        if !(self.plan_valid && self.plan_solved) || index < self.plan_start {
            return None;
        }
        let offset = index - self.plan_start;
        let base = if offset == 0 {
            self.nominal_initial
        } else {
            *self.nominal_states.get(offset - 1)?
        };
        self.propagate(offset, state - base, steps)
    }

    /// `δx` after `steps` stages from deviation `dx` at stage `offset` (the last solution's
    /// inputs), as an absolute state; `None` past the horizon.
    fn propagate(
        &self,
        offset: usize,
        mut dx: SVector<T, NX>,
        steps: usize,
    ) -> Option<SVector<T, NX>> {
        let end = offset.checked_add(steps).filter(|end| *end <= NP)?;
        for (i, stage) in self.horizon.stages().enumerate().take(end).skip(offset) {
            let inputs = self.solution.as_slice().get(i * NV..(i + 1) * NV)?;
            dx = stage.next_state(&dx, inputs);
        }
        let base = if end == 0 {
            self.nominal_initial
        } else {
            self.nominal_states[end - 1]
        };
        Some(base + dx)
    }

    /// The torques of the last plan, `Γ^d_{k+j} + δΓ*_j` for its `N_p` samples (unclamped):
    /// what a real-time loop hands to its control task ([`super::realtime`]). A plan whose
    /// solve did not end `solved` gives a [`TorquePlan::failed`] one (the WBC covers it).
    pub fn torque_plan(&self) -> TorquePlan<T, NA, NP> {
        if !(self.plan_valid && self.plan_solved) {
            return TorquePlan::failed(self.plan_start);
        }
        let mut torque = self.nominal_torque;
        for (j, t) in torque.iter_mut().enumerate() {
            for a in 0..NA.min(NV) {
                t[a] += self.solution[j * NV + a];
            }
        }
        TorquePlan::solved(self.plan_start, torque, self.plan_slack())
    }

    /// The plan's elastic hierarchy slack in m² (the QCQP's slack variable is in cost units,
    /// [`HierarchyMode::row_scale`]).
    fn plan_slack(&self) -> T {
        self.settings
            .condense
            .hierarchy
            .slack_from_qcqp(self.solution[NZ - 1])
    }

    /// Sample index the current plan started at.
    pub fn plan_start(&self) -> usize {
        self.plan_start
    }

    /// The warm start and hierarchy linearisation point `z̄` of the last [`Self::build`] (the
    /// previous solution shifted to the new start): what another form of the same QCQP needs.
    pub fn linearisation_point(&self) -> &SVector<T, NZ> {
        &self.warm
    }

    /// WBC at `state`, tracking the nominal's task references at `index`. Its workspace
    /// carries nothing from one call to the next, so it is on the stack for the call (after
    /// the plan, off the linearisation's peak): 3.4 KB of the paper controller's static RAM
    /// saved on a microcontroller. Not inlined: in the caller's frame the workspace would sit
    /// on the stack under the linearisation too (measured: peak stack +3.1 KB).
    #[inline(never)]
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
        let mut wbc = Wbc::<T, NQ, NA, NC, K>::new();
        wbc_fallback(
            &mut wbc,
            &mut self.next,
            model,
            nominal,
            &self.tasks,
            &self.settings,
            index,
            state,
        )
    }
}

/// The WBC fallback at `state`, tracking the nominal's task references at `index` (`point` is
/// scratch), within the settings' torque limit: what a step no solved plan covers gets, in
/// [`Mpc`] and in [`super::realtime::ControlTask`] alike.
#[allow(clippy::too_many_arguments)]
pub(crate) fn wbc_fallback<
    Model,
    Source,
    T: Real,
    const NQ: usize,
    const NA: usize,
    const NC: usize,
    const NX: usize,
    const NU: usize,
    const NT: usize,
    const K: usize,
>(
    wbc: &mut Wbc<T, NQ, NA, NC, K>,
    point: &mut NominalPoint<T, NX, NU, NT>,
    model: &Model,
    nominal: &Source,
    tasks: &TaskSet<T, K>,
    settings: &MpcSettings<T, NA>,
    index: usize,
    state: &SVector<T, NX>,
) -> Result<SVector<T, NA>, MpcError>
where
    Model: RobotModel<NQ, NA, NC>,
    Source: NominalSource<T, NX, NU, NT>,
{
    if !nominal.point(index, point) {
        return Err(MpcError::Nominal { index });
    }
    let refs = task_references(tasks, point);
    let q = SVector::<T, NQ>::from_fn(|j, _| state[j]);
    let qd = SVector::<T, NQ>::from_fn(|j, _| state[NQ + j]);
    wbc.torque_limit = settings
        .torque_limit
        .unwrap_or_else(|| SVector::from_element(infinity()));
    let gamma = wbc
        .compute(model, tasks, &refs, &q, &qd, &settings.wbc)
        .map_err(MpcError::Fallback)?;
    Ok(*gamma)
}

/// The WBC's per-task references from a nominal point's stacked ones (rows in task order).
fn task_references<T: Real, const K: usize, const NX: usize, const NU: usize, const NT: usize>(
    tasks: &TaskSet<T, K>,
    point: &NominalPoint<T, NX, NU, NT>,
) -> [TaskReference<T>; K] {
    let zero = SVector::<T, MAX_TASK_DIM>::zeros();
    let mut refs = [TaskReference {
        position: zero,
        velocity: zero,
        acceleration: zero,
    }; K];
    let mut row = 0;
    for (k, task) in tasks.tasks().iter().enumerate() {
        for r in 0..task.dim() {
            if row < NT {
                refs[k].position[r] = point.reference.position[row];
                refs[k].velocity[r] = point.reference.velocity[row];
                refs[k].acceleration[r] = point.reference.acceleration[row];
            }
            row += 1;
        }
    }
    refs
}

/// `StageLinearisation<…, NU, …>` viewed with `NV` in place of `NU` when the two are equal
/// (const generics cannot prove it; the check is at run time and compiles to nothing).
fn reinterpret_lin<
    T: Real,
    const NQ: usize,
    const NX: usize,
    const NU: usize,
    const NV: usize,
    const NC: usize,
    const NT: usize,
>(
    lin: &StageLinearisation<T, NQ, NX, NU, NC, NT>,
) -> Option<&StageLinearisation<T, NQ, NX, NV, NC, NT>> {
    if NU != NV {
        return None;
    }
    let any: &dyn core::any::Any = lin;
    any.downcast_ref()
}

/// Writes `make()` to `dst` in a frame of its own, so that building several large fields in
/// turn needs stack for one of them at a time, not for all.
///
/// # Safety
/// `dst` must be valid for writes and aligned; its old contents are overwritten, not dropped.
#[inline(never)]
unsafe fn emplace<V>(dst: *mut V, make: impl FnOnce() -> V) {
    // SAFETY: guaranteed by the caller.
    unsafe { dst.write(make()) }
}

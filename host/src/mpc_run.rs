//! The hierarchical MPC on the paper's scenario: a [`Controller`] for the shared closed-loop
//! runner, the paper's open-loop variant of Algorithm 1, solve statistics, the Clarabel
//! cross-check and the QCQP export.

use crate::clarabel_ref::{reference_settings, solve_clarabel};
use crate::qcqp::{QcqpProblem, QuadConstraint};
use crate::run::{Controller, Run};
use crate::scenario::Scenario;
use hmpc_core::model::RobotModel;
use hmpc_core::mpc::condense::HorizonQcqp;
use hmpc_core::mpc::controller::{Mpc, StepSource};
use hmpc_core::mpc::realtime::{plan_ahead, ControlTask, TorquePlan};
use hmpc_core::mpc::scorpio;
use hmpc_core::mpc::solver::{HorizonSolver, SolveSummary};
use hmpc_core::nominal::{NominalGenerator, NominalStage};
use hmpc_core::qcqp::{DataError, Settings, Status};
use hmpc_core::safety::SafetyCounters;
use nalgebra::SVector;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

/// The QCQP of one plan in the host's run-time-sized form (Clarabel, file export).
pub fn to_problem<
    const Z: usize,
    const E: usize,
    const G: usize,
    const H: usize,
    const R: usize,
    const L: usize,
>(
    qcqp: &HorizonQcqp<f64, Z, E, G, H, R, L>,
) -> QcqpProblem {
    let mut p = QcqpProblem::new(Z);
    p.p = qcqp.p.as_slice().to_vec();
    p.q = qcqp.q.as_slice().to_vec();
    p.a = qcqp.a_t.as_slice().to_vec();
    p.b = qcqp.b.as_slice().to_vec();
    p.g = qcqp.g_t.as_slice().to_vec();
    p.h = qcqp.h.as_slice().to_vec();
    p.lower = qcqp.lower.as_slice().to_vec();
    p.upper = qcqp.upper.as_slice().to_vec();
    for i in 0..qcqp.active_hierarchy.min(H) {
        let l_cols = (0..R)
            .map(|k| qcqp.quad_l.column(i * R + k).as_slice().to_vec())
            .collect();
        p.quadratic.push(QuadConstraint {
            l_cols,
            q: qcqp.quad_q.column(i).as_slice().to_vec(),
            r: qcqp.quad_r[i],
        });
    }
    p
}

/// The `hmpc qcqp solve` file format of a problem (dense rows; `null` = no bound).
pub fn problem_json(p: &QcqpProblem) -> Value {
    let n = p.n;
    let rows = |m: &[f64]| -> Vec<Vec<f64>> { m.chunks(n.max(1)).map(|r| r.to_vec()).collect() };
    let bound = |v: &[f64]| -> Vec<Value> {
        v.iter()
            .map(|x| if x.is_finite() { json!(x) } else { Value::Null })
            .collect()
    };
    let quadratic: Vec<Value> = p
        .quadratic
        .iter()
        .map(|c| {
            // P_i = L Lᵀ, dense.
            let mut dense = vec![0.0; n * n];
            for col in &c.l_cols {
                for r in 0..n {
                    if col[r] != 0.0 {
                        for s in 0..n {
                            dense[r * n + s] += col[r] * col[s];
                        }
                    }
                }
            }
            json!({"P": rows(&dense), "q": c.q, "r": c.r})
        })
        .collect();
    json!({
        "P": rows(&p.p),
        "q": p.q,
        "A": rows(&p.a),
        "b": p.b,
        "G": rows(&p.g),
        "h": p.h,
        "lower": bound(&p.lower),
        "upper": bound(&p.upper),
        "quadratic": quadratic,
    })
}

/// Worst disagreement between the hmpc solver and Clarabel over a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Agreement {
    /// `max |f_hmpc − f_clarabel| / max(1, |f_clarabel|)`.
    pub max_objective_rel_diff: f64,
    /// `max ‖x_hmpc − x_clarabel‖∞`.
    pub max_x_diff: f64,
    /// Problems compared.
    pub problems: usize,
    /// Problems Clarabel did not solve.
    pub clarabel_failures: usize,
}

impl Agreement {
    /// JSON object.
    pub fn to_json(&self) -> Value {
        json!({
            "max_objective_rel_diff": self.max_objective_rel_diff,
            "max_x_diff": self.max_x_diff,
            "problems": self.problems,
            "clarabel_failures": self.clarabel_failures,
        })
    }
}

/// What a run's solves did: times, iterations, methods, statuses, and the Clarabel agreement.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SolveStats {
    /// Solve wall times, µs.
    pub times_us: Vec<f64>,
    /// Iterations per solve.
    pub iterations: Vec<usize>,
    /// Solves the active-set method finished without interior-point iterations.
    pub active_set_solves: usize,
    /// Newton steps of the working-set method per solve (the active set's, or the polish's).
    pub newton_steps: Vec<usize>,
    /// Status counts by name.
    pub status_counts: BTreeMap<String, usize>,
    /// Solved plans whose hierarchy constraints bind: the plan without them (the same QCQP, its
    /// quadratic constraints dropped) costs less, by more than 1e-9 relative.
    pub plans_with_active_hierarchy: usize,
    /// Clarabel agreement so far (when checked).
    pub agreement: Agreement,
    /// Problems exported.
    pub exported: usize,
    /// First export error, if any.
    pub export_error: Option<String>,
}

/// A horizon solver `S` with timing, the optional Clarabel cross-check and the optional export.
pub struct CheckedSolver<S> {
    /// The solver (boxed: its workspace is large).
    pub inner: Box<S>,
    /// Statistics so far.
    pub stats: SolveStats,
    /// Cross-check against Clarabel.
    pub check: bool,
    /// Directory for `qcqp-NNNN.json` files.
    pub export_dir: Option<PathBuf>,
}

impl<S> CheckedSolver<S> {
    /// Wraps `inner`.
    pub fn new(inner: Box<S>, check: bool, export_dir: Option<PathBuf>) -> Self {
        Self {
            inner,
            stats: SolveStats::default(),
            check,
            export_dir,
        }
    }
}

impl<
        S: HorizonSolver<f64, Z, E, G, H, R, L>,
        const Z: usize,
        const E: usize,
        const G: usize,
        const H: usize,
        const R: usize,
        const L: usize,
    > HorizonSolver<f64, Z, E, G, H, R, L> for CheckedSolver<S>
{
    fn solve(
        &mut self,
        problem: &mut HorizonQcqp<f64, Z, E, G, H, R, L>,
        warm_start: &SVector<f64, Z>,
        solution: &mut SVector<f64, Z>,
    ) -> Result<SolveSummary<f64>, DataError> {
        let start = Instant::now();
        let summary = self.inner.solve(problem, warm_start, solution)?;
        let stats = &mut self.stats;
        stats.times_us.push(start.elapsed().as_secs_f64() * 1e6);
        stats.iterations.push(summary.iterations);
        stats.active_set_solves += usize::from(summary.active_set);
        stats.newton_steps.push(summary.newton_steps);
        *stats
            .status_counts
            .entry(summary.status.name().to_string())
            .or_insert(0) += 1;
        let p = to_problem(problem);
        if summary.status == Status::Solved && !p.quadratic.is_empty() {
            let mut free = p.clone();
            free.quadratic.clear();
            if let Ok(r) = free.solve_hmpc::<f64>(&Settings::default()) {
                let with = p.objective(solution.as_slice());
                if r.status == Status::Solved && r.objective < with - 1e-9 * (1.0 + with.abs()) {
                    stats.plans_with_active_hierarchy += 1;
                }
            }
        }
        if self.check || self.export_dir.is_some() {
            if let Some(dir) = &self.export_dir {
                let path = dir.join(format!("qcqp-{:04}.json", stats.exported));
                let text = problem_json(&p).to_string();
                if let Err(e) = std::fs::write(&path, text) {
                    stats
                        .export_error
                        .get_or_insert(format!("{}: {e}", path.display()));
                }
                stats.exported += 1;
            }
            if self.check {
                // Clarabel at 1e-12: at its default-like 1e-9 its x is determined only to ~1e-5
                // along P's flat directions (the 1e-6 input regularisation), not a reference.
                match solve_clarabel(&p, reference_settings(1e-12)) {
                    Ok(r) if r.status == Status::Solved => {
                        let f = p.objective(solution.as_slice());
                        let rel = (f - r.objective).abs() / r.objective.abs().max(1.0);
                        let dx = solution
                            .iter()
                            .zip(&r.x)
                            .map(|(a, b)| (a - b).abs())
                            .fold(0.0, f64::max);
                        let a = &mut stats.agreement;
                        a.max_objective_rel_diff = a.max_objective_rel_diff.max(rel);
                        a.max_x_diff = a.max_x_diff.max(dx);
                        a.problems += 1;
                    }
                    _ => stats.agreement.clarabel_failures += 1,
                }
            }
        }
        Ok(summary)
    }
}

/// How Algorithm 1 gets the state it re-plans from (`--mode`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Mode {
    /// From the measured state of the nonlinear plant (default).
    ClosedLoop,
    /// From the QCQP's own prediction `x*_{N_e}` (the paper's Algorithm 1); the recorded
    /// trajectory is the prediction.
    PaperOpenLoop,
}

impl Mode {
    /// `"closed-loop"` or `"paper-open-loop"`.
    pub fn name(self) -> &'static str {
        match self {
            Mode::ClosedLoop => "closed-loop",
            Mode::PaperOpenLoop => "paper-open-loop",
        }
    }
}

/// When a plan takes effect (`[mpc] schedule` of a scenario file).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Schedule {
    /// At the sample it was planned from (the paper's Algorithm 1; a re-plan is instant).
    #[default]
    Instant,
    /// `N_e` samples later, from the state the plan in force predicts there: a re-plan
    /// spread over the `N_e` control periods it has on a microcontroller
    /// (`hmpc_core::mpc::realtime`, what the firmware's control loop runs).
    RealTime,
}

impl Schedule {
    /// `"instant"` or `"real-time"`.
    pub fn name(self) -> &'static str {
        match self {
            Schedule::Instant => "instant",
            Schedule::RealTime => "real-time",
        }
    }
}

/// Nominal stages for a whole run of `scenario` with horizon `horizon` (`N + N_p + 1`
/// samples).
pub fn nominal_stages<R, const NQ: usize, const NA: usize, const NC: usize, const K: usize>(
    scenario: &Scenario<R, NQ, NA, NC, K>,
    horizon: usize,
) -> Result<Vec<NominalStage<f64, NQ, NA, NC, K>>, String>
where
    R: RobotModel<NQ, NA, NC>,
{
    let settings = scenario.nominal;
    let mut generator = NominalGenerator::<f64, NQ, NA, NC, K>::new(scenario.q0, scenario.qd0);
    let mut stages = vec![NominalStage::zeros(); scenario.steps + horizon + 1];
    generator
        .fill_window(
            &scenario.model,
            &scenario.tasks,
            &scenario.trajectory,
            &settings,
            0,
            &mut stages,
        )
        .map_err(|e| format!("nominal trajectory: {e:?}"))?;
    Ok(stages)
}

/// What an MPC run did, for any robot: the solver's statistics and the controller's.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MpcStats {
    /// The solves.
    pub solver: SolveStats,
    /// Steps whose torque came from the WBC fallback.
    pub fallback_steps: usize,
    /// Largest elastic hierarchy slack of any plan (m²).
    pub max_hierarchy_slack: f64,
    /// Wall time of each re-planning step (linearise + build + solve), µs.
    pub step_times_us: Vec<f64>,
}

impl MpcStats {
    /// The solve statistics as the JSON keys of `hmpc simulate --controller mpc`.
    pub fn to_json(&self) -> Value {
        let s = &self.solver;
        json!({
            "solve_status_counts": s.status_counts,
            "fallback_steps": self.fallback_steps,
            "solve_time_us": {"median": median(&s.times_us), "max": max(&s.times_us)},
            "step_time_us": {"median": median(&self.step_times_us), "max": max(&self.step_times_us)},
            "solver_iterations": {
                "median": median(&s.iterations.iter().map(|&i| i as f64).collect::<Vec<_>>()),
                "max": s.iterations.iter().copied().max().unwrap_or(0),
            },
            "newton_steps": {
                "median": median(&s.newton_steps.iter().map(|&i| i as f64).collect::<Vec<_>>()),
                "max": s.newton_steps.iter().copied().max().unwrap_or(0),
            },
            "solves": s.times_us.len(),
            "active_set_solves": s.active_set_solves,
            "max_hierarchy_slack": self.max_hierarchy_slack,
            "plans_with_active_hierarchy": s.plans_with_active_hierarchy,
        })
    }
}

/// The MPC of one controller layout (the sizes of a `hmpc_core::mpc_types!` module) with
/// solver `S`, as a [`Controller`] of the shared runner.
pub struct MpcController<
    S,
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
    /// The controller (boxed: it is large).
    pub mpc:
        Box<Mpc<f64, NQ, NA, NC, NX, NU, NV, NE, NT, K, NP, NZ, NEQ, NG, NH, NRH, NQL, NZP, NGR>>,
    /// The solver with statistics.
    pub solver: CheckedSolver<S>,
    /// Nominal stages of the run.
    pub stages: Vec<NominalStage<f64, NQ, NA, NC, K>>,
    /// Steps whose torque came from the WBC fallback.
    pub fallback_steps: usize,
    /// Largest elastic hierarchy slack of any plan (m²).
    pub max_hierarchy_slack: f64,
    /// Wall time of each re-planning step (linearise + build + solve), µs.
    pub step_times_us: Vec<f64>,
    /// When plans take effect.
    pub schedule: Schedule,
    /// The control-task half of [`Schedule::RealTime`] (made at the first step).
    control: Option<Box<ControlTask<f64, NQ, NA, NC, NX, NU, NT, K, NP>>>,
    /// A plan made but not yet handed to the control task.
    handover: Option<TorquePlan<f64, NA, NP>>,
}

/// The paper's MPC ([`scorpio::np10`]) with the hmpc solver.
pub type PaperMpcController = MpcController<
    scorpio::np10::Solver<f64>,
    { scorpio::np10::NQ },
    { scorpio::np10::NA },
    { scorpio::np10::NC },
    { scorpio::np10::NX },
    { scorpio::np10::NU },
    { scorpio::np10::NV },
    { scorpio::np10::NE },
    { scorpio::np10::NT },
    { scorpio::np10::K },
    { scorpio::np10::NP },
    { scorpio::np10::NZ },
    { scorpio::np10::NEQ },
    { scorpio::np10::NG },
    { scorpio::np10::NH },
    { scorpio::np10::NRH },
    { scorpio::np10::NQL },
    { scorpio::np10::NZP },
    { scorpio::np10::NGR },
>;

impl PaperMpcController {
    /// The paper's MPC with `settings` and its tasks, the Clarabel check on or off, and an
    /// optional export directory.
    pub fn paper(
        settings: scorpio::np10::Settings<f64>,
        check: bool,
        export_dir: Option<PathBuf>,
    ) -> Result<Self, String> {
        let tasks = scorpio::paper_tasks().map_err(|e| format!("tasks: {e:?}"))?;
        Ok(Self::new(
            Box::new(scorpio::np10::Mpc::new(settings, tasks)),
            CheckedSolver::new(
                Box::new(scorpio::np10::Solver::new(scorpio::solver_settings())),
                check,
                export_dir,
            ),
        ))
    }
}

impl<
        S,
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
    > MpcController<S, NQ, NA, NC, NX, NU, NV, NE, NT, K, NP, NZ, NEQ, NG, NH, NRH, NQL, NZP, NGR>
where
    S: HorizonSolver<f64, NZ, NEQ, NG, NH, NRH, NQL>,
{
    /// `mpc` stepped with `solver`.
    pub fn new(
        mpc: Box<
            Mpc<f64, NQ, NA, NC, NX, NU, NV, NE, NT, K, NP, NZ, NEQ, NG, NH, NRH, NQL, NZP, NGR>,
        >,
        solver: CheckedSolver<S>,
    ) -> Self {
        Self {
            mpc,
            solver,
            stages: Vec::new(),
            fallback_steps: 0,
            max_hierarchy_slack: 0.0,
            step_times_us: Vec::new(),
            schedule: Schedule::Instant,
            control: None,
            handover: None,
        }
    }

    /// `self` with plans taking effect on `schedule`.
    pub fn with_schedule(mut self, schedule: Schedule) -> Self {
        self.schedule = schedule;
        self
    }

    /// One period of [`Schedule::RealTime`] from the sample `x` (`None`: it did not arrive):
    /// the control task, then, when it asks for one, the re-plan (instant on the host).
    fn real_time_step<R: RobotModel<NQ, NA, NC>>(
        &mut self,
        scenario: &Scenario<R, NQ, NA, NC, K>,
        step: usize,
        x: Option<&SVector<f64, NX>>,
    ) -> Result<SVector<f64, NA>, String> {
        let table = scenario.nominal_table(&self.stages);
        let failed = |e| format!("MPC failed at step {step}: {e:?}");
        let control = self.control.get_or_insert_with(|| {
            Box::new(ControlTask::new(self.mpc.settings, self.mpc.tasks.clone()))
        });
        // The re-plan, timed; its plan waits in `handover` for the next period.
        let mut replan = |x: &SVector<f64, NX>, lead: usize| {
            let start = Instant::now();
            let (_, plan) = plan_ahead(
                self.mpc.as_mut(),
                &scenario.model,
                &table,
                &mut self.solver,
                step,
                x,
                lead,
            );
            self.step_times_us.push(start.elapsed().as_secs_f64() * 1e6);
            plan
        };
        if let (Some(x), false, None) = (x, control.has_plan(), &self.handover) {
            // The first plan, from the first sample, in force at once (set-up on the MCU).
            self.handover = Some(replan(x, 0));
        }
        let out = control
            .period(&scenario.model, &table, step, x, self.handover.take())
            .map_err(failed)?;
        if out.source == StepSource::Fallback {
            self.fallback_steps += 1;
        }
        self.max_hierarchy_slack = self.max_hierarchy_slack.max(out.hierarchy_slack);
        if let (true, Some(x)) = (out.replan, x) {
            let lead = out.replan_start - step;
            self.handover = Some(replan(x, lead));
        }
        Ok(out.torque)
    }

    /// One step from an arbitrary state (open loop uses the prediction).
    fn step_from<R: RobotModel<NQ, NA, NC>>(
        &mut self,
        scenario: &Scenario<R, NQ, NA, NC, K>,
        step: usize,
        x: &SVector<f64, NX>,
    ) -> Result<SVector<f64, NA>, String> {
        if self.schedule == Schedule::RealTime {
            return self.real_time_step(scenario, step, Some(x));
        }
        let table = scenario.nominal_table(&self.stages);
        let start = Instant::now();
        let out = self
            .mpc
            .step(&scenario.model, &table, &mut self.solver, step, x)
            .map_err(|e| format!("MPC failed at step {step}: {e:?}"))?;
        if out.solve.is_some() {
            self.step_times_us.push(start.elapsed().as_secs_f64() * 1e6);
        }
        if out.source == StepSource::Fallback {
            self.fallback_steps += 1;
        }
        self.max_hierarchy_slack = self.max_hierarchy_slack.max(out.hierarchy_slack);
        Ok(out.torque)
    }
}

/// `[q; q̇]`.
fn state<const NQ: usize, const NX: usize>(
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
) -> SVector<f64, NX> {
    let mut x = SVector::<f64, NX>::zeros();
    x.fixed_rows_mut::<NQ>(0).copy_from(q);
    x.fixed_rows_mut::<NQ>(NQ).copy_from(qd);
    x
}

/// Median (0 for none).
pub fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    let m = s.len() / 2;
    if s.len() % 2 == 1 {
        s[m]
    } else {
        0.5 * (s[m - 1] + s[m])
    }
}

fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(0.0, f64::max)
}

impl<
        R: RobotModel<NQ, NA, NC>,
        S,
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
    > Controller<R, NQ, NA, NC, K>
    for MpcController<S, NQ, NA, NC, NX, NU, NV, NE, NT, K, NP, NZ, NEQ, NG, NH, NRH, NQL, NZP, NGR>
where
    S: HorizonSolver<f64, NZ, NEQ, NG, NH, NRH, NQL>,
{
    fn name(&self) -> &str {
        "mpc"
    }

    fn reset(&mut self, scenario: &Scenario<R, NQ, NA, NC, K>) -> Result<(), String> {
        self.stages = nominal_stages(scenario, NP)?;
        self.mpc.reset();
        self.fallback_steps = 0;
        self.control = None;
        self.handover = None;
        Ok(())
    }

    fn command(
        &mut self,
        scenario: &Scenario<R, NQ, NA, NC, K>,
        step: usize,
        _t: f64,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) -> Result<SVector<f64, NA>, String> {
        self.step_from(scenario, step, &state::<NQ, NX>(q, qd))
    }

    fn missing_sample(
        &mut self,
        scenario: &Scenario<R, NQ, NA, NC, K>,
        step: usize,
        _t: f64,
    ) -> Result<SVector<f64, NA>, String> {
        if self.schedule == Schedule::RealTime {
            return self.real_time_step(scenario, step, None);
        }
        self.mpc
            .missing_sample(step)
            .map(|out| out.torque)
            .map_err(|e| format!("MPC failed at step {step}: {e:?}"))
    }

    fn safety(&self) -> SafetyCounters {
        match &self.control {
            Some(control) => control.safety_counters(),
            None => self.mpc.safety_counters(),
        }
    }
}

/// Clarabel as a [`HorizonSolver`] (the condensed problem, built fresh per solve as an MPC
/// step would): the reference back end of the benchmark.
pub struct ClarabelSolver {
    /// Gap and feasibility tolerance.
    pub tolerance: f64,
}

impl<
        const Z: usize,
        const E: usize,
        const G: usize,
        const H: usize,
        const R: usize,
        const L: usize,
    > HorizonSolver<f64, Z, E, G, H, R, L> for ClarabelSolver
{
    fn solve(
        &mut self,
        problem: &mut HorizonQcqp<f64, Z, E, G, H, R, L>,
        _warm_start: &SVector<f64, Z>,
        solution: &mut SVector<f64, Z>,
    ) -> Result<SolveSummary<f64>, DataError> {
        let p = to_problem(problem);
        match solve_clarabel(&p, reference_settings(self.tolerance)) {
            Ok(r) => {
                for (s, x) in solution.iter_mut().zip(&r.x) {
                    *s = *x;
                }
                Ok(SolveSummary {
                    status: r.status,
                    iterations: r.iterations,
                    active_set: false,
                    newton_steps: 0,
                    objective: r.objective,
                })
            }
            Err(_) => Ok(SolveSummary {
                status: Status::NumericalError,
                iterations: 0,
                active_set: false,
                newton_steps: 0,
                objective: f64::NAN,
            }),
        }
    }
}

/// What a run needs of an MPC controller beyond [`Controller`]: the paper's open loop and
/// the statistics.
pub trait MpcRun<R, const NQ: usize, const NA: usize, const NC: usize, const K: usize>:
    Controller<R, NQ, NA, NC, K>
{
    /// The paper's open-loop Algorithm 1: each plan starts from the previous plan's prediction
    /// `x*_{N_e}`; the recorded states are the predictions (no plant).
    fn run_open_loop(&mut self, scenario: &Scenario<R, NQ, NA, NC, K>) -> Result<Run, String>;

    /// What the run did so far.
    fn stats(&self) -> MpcStats;

    /// The solve statistics as the JSON keys of `hmpc simulate --controller mpc`.
    fn stats_json(&self) -> Value {
        self.stats().to_json()
    }
}

impl<
        R: RobotModel<NQ, NA, NC>,
        S,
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
    > MpcRun<R, NQ, NA, NC, K>
    for MpcController<S, NQ, NA, NC, NX, NU, NV, NE, NT, K, NP, NZ, NEQ, NG, NH, NRH, NQL, NZP, NGR>
where
    S: HorizonSolver<f64, NZ, NEQ, NG, NH, NRH, NQL>,
{
    fn run_open_loop(&mut self, scenario: &Scenario<R, NQ, NA, NC, K>) -> Result<Run, String> {
        Controller::<R, NQ, NA, NC, K>::reset(self, scenario)?;
        let ne = self.mpc.settings.execution_steps;
        let mut x = state::<NQ, NX>(&scenario.q0, &scenario.qd0);
        let mut plan_origin = x;
        let mut samples = Vec::with_capacity(scenario.steps + 1);
        let mut last = SVector::<f64, NA>::zeros();
        for i in 0..=scenario.steps {
            let t = i as f64 * scenario.dt;
            if i < scenario.steps {
                // Re-plan from the prediction at the window boundaries; in between, x follows
                // the current plan's prediction.
                if i % ne == 0 {
                    plan_origin = x;
                }
                last = self.step_from(scenario, i, &plan_origin)?;
            }
            let q: SVector<f64, NQ> = x.fixed_rows::<NQ>(0).into_owned();
            let qd: SVector<f64, NQ> = x.fixed_rows::<NQ>(NQ).into_owned();
            let mut residual = SVector::<f64, NC>::zeros();
            scenario.model.loop_residual(&q, &mut residual);
            samples.push(scenario.sample(t, &q, &qd, &last, residual.norm())?);
            let into_plan = i + 1 - self.mpc.plan_start();
            x = self
                .mpc
                .predicted_state(into_plan)
                .ok_or_else(|| format!("no prediction at step {i}"))?;
        }
        let max_loop_residual = samples.iter().map(|s| s.loop_residual).fold(0.0, f64::max);
        let mut record = scenario.record("mpc", samples, max_loop_residual);
        record.rejected_samples = self.mpc.safety_counters().rejected_samples;
        Ok(record)
    }

    fn stats(&self) -> MpcStats {
        MpcStats {
            solver: self.solver.stats.clone(),
            fallback_steps: self.fallback_steps,
            max_hierarchy_slack: self.max_hierarchy_slack,
            step_times_us: self.step_times_us.clone(),
        }
    }
}

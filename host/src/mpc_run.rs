//! The hierarchical MPC on the paper's scenario: a [`Controller`] for the shared closed-loop
//! runner, the paper's open-loop variant of Algorithm 1, solve statistics, the Clarabel
//! cross-check and the QCQP export.

use crate::clarabel_ref::{reference_settings, solve_clarabel};
use crate::qcqp::{QcqpProblem, QuadConstraint};
use crate::scenario::{Controller, Run, Sample, Scenario, NA, NC, NQ};
use hmpc_core::mpc::condense::HorizonQcqp;
use hmpc_core::mpc::controller::StepSource;
use hmpc_core::mpc::scorpio::{self, ScorpioMpc10, ScorpioSolver10};
use hmpc_core::mpc::solver::{HorizonSolver, SolveSummary};
use hmpc_core::nominal::{NominalGenerator, NominalSettings, NominalStage};
use hmpc_core::qcqp::{DataError, Settings, Status};
use nalgebra::SVector;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

/// The paper's controller sizes ([`scorpio::np10`], derived by `hmpc_core::mpc_types!`).
pub use hmpc_core::mpc::scorpio::np10::{NEQ, NG, NH, NP, NQL, NRH, NZ};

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

/// The hmpc solver with timing, the optional Clarabel cross-check and the optional export.
pub struct CheckedSolver {
    /// The solver.
    pub inner: Box<ScorpioSolver10<f64>>,
    /// Solve wall times, µs.
    pub times_us: Vec<f64>,
    /// Iterations per solve.
    pub iterations: Vec<usize>,
    /// Solves the active-set method finished without interior-point iterations.
    pub active_set_solves: usize,
    /// Status counts by name.
    pub status_counts: BTreeMap<String, usize>,
    /// Cross-check against Clarabel.
    pub check: bool,
    /// Clarabel agreement so far.
    pub agreement: Agreement,
    /// Directory for `qcqp-NNNN.json` files.
    pub export_dir: Option<PathBuf>,
    /// Problems exported.
    pub exported: usize,
    /// First export error, if any.
    pub export_error: Option<String>,
}

impl CheckedSolver {
    /// A solver with default settings.
    pub fn new(settings: Settings<f64>, check: bool, export_dir: Option<PathBuf>) -> Self {
        Self {
            inner: Box::new(ScorpioSolver10::new(settings)),
            times_us: Vec::new(),
            iterations: Vec::new(),
            active_set_solves: 0,
            status_counts: BTreeMap::new(),
            check,
            agreement: Agreement::default(),
            export_dir,
            exported: 0,
            export_error: None,
        }
    }
}

impl HorizonSolver<f64, NZ, NEQ, NG, NH, NRH, NQL> for CheckedSolver {
    fn solve(
        &mut self,
        problem: &mut HorizonQcqp<f64, NZ, NEQ, NG, NH, NRH, NQL>,
        warm_start: &SVector<f64, NZ>,
        solution: &mut SVector<f64, NZ>,
    ) -> Result<SolveSummary<f64>, DataError> {
        let start = Instant::now();
        let summary = self.inner.solve(problem, warm_start, solution)?;
        self.times_us.push(start.elapsed().as_secs_f64() * 1e6);
        self.iterations.push(summary.iterations);
        self.active_set_solves += usize::from(summary.active_set);
        *self
            .status_counts
            .entry(summary.status.name().to_string())
            .or_insert(0) += 1;
        if self.check || self.export_dir.is_some() {
            let p = to_problem(problem);
            if let Some(dir) = &self.export_dir {
                let path = dir.join(format!("qcqp-{:04}.json", self.exported));
                let text = problem_json(&p).to_string();
                if let Err(e) = std::fs::write(&path, text) {
                    self.export_error
                        .get_or_insert(format!("{}: {e}", path.display()));
                }
                self.exported += 1;
            }
            if self.check {
                match solve_clarabel(&p, reference_settings(1e-9)) {
                    Ok(r) if r.status == Status::Solved => {
                        let f = p.objective(solution.as_slice());
                        let rel = (f - r.objective).abs() / r.objective.abs().max(1.0);
                        let dx = solution
                            .iter()
                            .zip(&r.x)
                            .map(|(a, b)| (a - b).abs())
                            .fold(0.0, f64::max);
                        let a = &mut self.agreement;
                        a.max_objective_rel_diff = a.max_objective_rel_diff.max(rel);
                        a.max_x_diff = a.max_x_diff.max(dx);
                        a.problems += 1;
                    }
                    _ => self.agreement.clarabel_failures += 1,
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

/// Nominal stages for a whole run (`N + N_p + 1` samples).
pub fn nominal_stages(
    scenario: &Scenario,
) -> Result<Vec<NominalStage<f64, NQ, NA, NC, 2>>, String> {
    let settings = NominalSettings::with_period(scenario.dt);
    let mut generator = NominalGenerator::<f64, NQ, NA, NC, 2>::new(scenario.q0, scenario.qd0);
    let mut stages = vec![NominalStage::zeros(); scenario.steps + NP + 1];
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

/// The MPC as a [`Controller`] of the shared runner.
pub struct MpcController {
    /// The controller (boxed: it is large).
    pub mpc: Box<ScorpioMpc10<f64>>,
    /// The solver with statistics.
    pub solver: CheckedSolver,
    /// Nominal stages of the run.
    pub stages: Vec<NominalStage<f64, NQ, NA, NC, 2>>,
    /// Steps whose torque came from the WBC fallback.
    pub fallback_steps: usize,
    /// Largest elastic hierarchy slack of any plan (m²).
    pub max_hierarchy_slack: f64,
    /// Wall time of each re-planning step (linearise + build + solve), µs.
    pub step_times_us: Vec<f64>,
}

impl MpcController {
    /// An MPC with `settings`, the Clarabel check on or off, and an optional export directory.
    pub fn new(
        settings: scorpio::np10::Settings<f64>,
        check: bool,
        export_dir: Option<PathBuf>,
    ) -> Result<Self, String> {
        let tasks = scorpio::paper_tasks().map_err(|e| format!("tasks: {e:?}"))?;
        Ok(Self {
            mpc: Box::new(ScorpioMpc10::new(settings, tasks)),
            solver: CheckedSolver::new(scorpio::solver_settings(), check, export_dir),
            stages: Vec::new(),
            fallback_steps: 0,
            max_hierarchy_slack: 0.0,
            step_times_us: Vec::new(),
        })
    }

    /// One step from an arbitrary state (open loop uses the prediction).
    fn step_from(
        &mut self,
        scenario: &Scenario,
        step: usize,
        x: &scorpio::np10::State<f64>,
    ) -> Result<SVector<f64, NA>, String> {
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

    /// The solve statistics as the JSON keys of `hmpc simulate --controller mpc`.
    pub fn stats_json(&self) -> Value {
        json!({
            "solve_status_counts": self.solver.status_counts,
            "fallback_steps": self.fallback_steps,
            "solve_time_us": {"median": median(&self.solver.times_us), "max": max(&self.solver.times_us)},
            "step_time_us": {"median": median(&self.step_times_us), "max": max(&self.step_times_us)},
            "solver_iterations": {
                "median": median(&self.solver.iterations.iter().map(|&i| i as f64).collect::<Vec<_>>()),
                "max": self.solver.iterations.iter().copied().max().unwrap_or(0),
            },
            "solves": self.solver.times_us.len(),
            "active_set_solves": self.solver.active_set_solves,
            "max_hierarchy_slack": self.max_hierarchy_slack,
        })
    }
}

fn state(q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> scorpio::np10::State<f64> {
    let mut x = scorpio::np10::State::<f64>::zeros();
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

impl Controller for MpcController {
    fn name(&self) -> &str {
        "mpc"
    }

    fn reset(&mut self, scenario: &Scenario) -> Result<(), String> {
        self.stages = nominal_stages(scenario)?;
        self.mpc.reset();
        self.fallback_steps = 0;
        Ok(())
    }

    fn command(
        &mut self,
        scenario: &Scenario,
        step: usize,
        _t: f64,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) -> Result<SVector<f64, NA>, String> {
        self.step_from(scenario, step, &state(q, qd))
    }
}

/// The paper's open-loop Algorithm 1: each plan starts from the previous plan's prediction
/// `x*_{N_e}`; the recorded states are the predictions (no plant).
pub fn run_open_loop(scenario: &Scenario, mpc: &mut MpcController) -> Result<Run, String> {
    mpc.reset(scenario)?;
    let ne = mpc.mpc.settings.execution_steps;
    let mut x = state(&scenario.q0, &scenario.qd0);
    let mut plan_origin = x;
    let mut samples = Vec::with_capacity(scenario.steps + 1);
    let mut last = SVector::<f64, NA>::zeros();
    for i in 0..=scenario.steps {
        let t = i as f64 * scenario.dt;
        if i < scenario.steps {
            // Re-plan from the prediction at the window boundaries; in between, x follows the
            // current plan's prediction.
            if i % ne == 0 {
                plan_origin = x;
            }
            last = mpc.step_from(scenario, i, &plan_origin)?;
        }
        let q: SVector<f64, NQ> = x.fixed_rows::<NQ>(0).into_owned();
        let mut residual = SVector::<f64, NC>::zeros();
        hmpc_core::model::RobotModel::loop_residual(&scenario.model, &q, &mut residual);
        samples.push(Sample {
            t,
            q: q.into(),
            qd: x.fixed_rows::<NQ>(NQ).into_owned().into(),
            gamma: last.into(),
            desired: scenario.desired(t),
            actual: scenario.actual(&q)?,
            loop_residual: residual.norm(),
        });
        let into_plan = i + 1 - mpc.mpc.plan_start();
        x = mpc
            .mpc
            .predicted_state(into_plan)
            .ok_or_else(|| format!("no prediction at step {i}"))?;
    }
    let max_loop_residual = samples.iter().map(|s| s.loop_residual).fold(0.0, f64::max);
    Ok(Run {
        controller: "mpc".into(),
        scenario: scenario.name.into(),
        task_names: scenario.task_names(),
        axis_names: scenario.axis_names(),
        samples,
        max_loop_residual,
        steps: scenario.steps,
    })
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
                    objective: r.objective,
                })
            }
            Err(_) => Ok(SolveSummary {
                status: Status::NumericalError,
                iterations: 0,
                active_set: false,
                objective: f64::NAN,
            }),
        }
    }
}

//! Helpers shared by several test modules of the suite (each uses only some of them).
#![allow(dead_code)]

use hmpc::qcqp::random::Shape;
use hmpc::qcqp::QcqpResult;
use hmpc_core::models::ScorpioReduced;
use hmpc_core::mpc::condense::HorizonQcqp;
use hmpc_core::mpc::nominal_table::NominalTable;
use hmpc_core::mpc::scorpio::{self, np10, ScorpioSolver10};
use hmpc_core::mpc::solver::{HorizonSolver, SolveSummary};
use hmpc_core::nominal::{NominalGenerator, NominalSettings, NominalStage};
use hmpc_core::qcqp::{DataError, Status};
use hmpc_core::real::Real;
use hmpc_core::task::{LinearTrajectory, TaskSet};
use nalgebra::{SMatrix, SVector};

/// Central finite differences (step 1e-6) of `f` at `at`: column `k` is `∂f/∂x_k`.
pub fn fd<const R: usize, const N: usize>(
    f: impl Fn(&SVector<f64, N>) -> SVector<f64, R>,
    at: &SVector<f64, N>,
) -> SMatrix<f64, R, N> {
    let mut out = SMatrix::<f64, R, N>::zeros();
    let h = 1e-6;
    for k in 0..N {
        let (mut p, mut n) = (*at, *at);
        p[k] += h;
        n[k] -= h;
        out.set_column(k, &((f(&p) - f(&n)) / (2.0 * h)));
    }
    out
}

/// Scorpio's (rigid-wrist) state `[q; q̇]`.
pub type X = np10::State<f64>;

/// The nominal state at sample `i`.
pub fn nominal_state(stages: &[np10::NominalStage<f64>], i: usize) -> X {
    let mut x = X::zeros();
    x.fixed_rows_mut::<{ np10::NQ }>(0).copy_from(&stages[i].q);
    x.fixed_rows_mut::<{ np10::NQ }>(np10::NQ)
        .copy_from(&stages[i].qd);
    x
}

/// A perturbation along the loop-closure null space (keeps the loops closed to first order):
/// yaw1, pitch1 (+ its passive followers), yaw2, pitch2 (+ followers), velocities 5× as large.
pub fn perturbation(scale: f64) -> X {
    let mut d = X::zeros();
    let dq = [0.02, 0.015, -0.015, 0.015, -0.01, 0.02, -0.02, 0.02];
    for j in 0..8 {
        d[j] = scale * dq[j];
        d[8 + j] = scale * 5.0 * dq[j];
    }
    d
}

/// The random QCQP shapes the solver is checked on against Clarabel: tiny unconstrained,
/// small with every kind of constraint, medium rank 1 and rank 3, and the MPC's.
pub const SHAPES: [Shape; 5] = [
    Shape {
        n: 3,
        n_eq: 0,
        n_ineq: 0,
        bounds: false,
        n_quad: 0,
        rank: 0,
    },
    Shape {
        n: 6,
        n_eq: 1,
        n_ineq: 2,
        bounds: true,
        n_quad: 1,
        rank: 2,
    },
    Shape {
        n: 15,
        n_eq: 4,
        n_ineq: 8,
        bounds: false,
        n_quad: 3,
        rank: 1,
    },
    Shape {
        n: 20,
        n_eq: 5,
        n_ineq: 6,
        bounds: true,
        n_quad: 3,
        rank: 3,
    },
    Shape::MPC,
];

/// `‖x − x_ref‖∞ / (1 + ‖x_ref‖∞)`, the agreement measure of the solver tests.
pub fn x_error(ours: &QcqpResult, reference: &[f64]) -> f64 {
    let scale = 1.0 + reference.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    ours.x
        .iter()
        .zip(reference)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
        / scale
}

/// The paper's nominal in `T`, generated from its initial state as the controller's own type
/// would (as the firmware does for f32), with its tasks and trajectory.
pub struct PaperNominal<T: Real> {
    /// The stages from sample 0.
    pub stages: Vec<NominalStage<T, 8, 4, 4, 2>>,
    /// The paper's tasks.
    pub tasks: TaskSet<T, 2>,
    /// The paper's trajectory.
    pub trajectory: LinearTrajectory<T, 2>,
}

impl<T: Real> PaperNominal<T> {
    /// `steps` stages from sample 0.
    pub fn new(steps: usize) -> Self {
        let q0 =
            SVector::<T, 8>::from_fn(|j, _| nalgebra::convert(ScorpioReduced::PAPER_INITIAL[j]));
        let mut generator = NominalGenerator::<T, 8, 4, 4, 2>::new(q0, SVector::zeros());
        let mut stages = vec![NominalStage::zeros(); steps];
        let (tasks, trajectory) = (
            scorpio::paper_tasks::<T>().unwrap(),
            scorpio::paper_trajectory(),
        );
        generator
            .fill_window(
                &scorpio::MODEL,
                &tasks,
                &trajectory,
                &NominalSettings::with_period(nalgebra::convert(scorpio::DT)),
                0,
                &mut stages,
            )
            .unwrap();
        Self {
            stages,
            tasks,
            trajectory,
        }
    }

    /// The controller's view of it.
    pub fn table(&self) -> NominalTable<'_, T, LinearTrajectory<T, 2>, 8, 4, 4, 2> {
        NominalTable {
            stages: &self.stages,
            tasks: &self.tasks,
            trajectory: &self.trajectory,
            t0: nalgebra::convert(0.0),
            dt: nalgebra::convert(scorpio::DT),
        }
    }

    /// The nominal state at `index`, perturbed.
    pub fn perturbed_state(&self, index: usize) -> SVector<T, 16> {
        let mut x = SVector::<T, 16>::zeros();
        x.fixed_rows_mut::<8>(0).copy_from(&self.stages[index].q);
        x.fixed_rows_mut::<8>(8).copy_from(&self.stages[index].qd);
        x + perturbation(0.3).cast::<T>()
    }
}

/// The crate's solver, with the solve of call `fail_at` reported `MaxIterations`.
pub struct FailOnce {
    inner: Box<ScorpioSolver10<f64>>,
    calls: usize,
    fail_at: usize,
}

impl
    HorizonSolver<
        f64,
        { np10::NZ },
        { np10::NEQ },
        { np10::NG },
        { np10::NH },
        { np10::NRH },
        { np10::NQL },
    > for FailOnce
{
    fn solve(
        &mut self,
        problem: &mut HorizonQcqp<
            f64,
            { np10::NZ },
            { np10::NEQ },
            { np10::NG },
            { np10::NH },
            { np10::NRH },
            { np10::NQL },
        >,
        warm_start: &SVector<f64, { np10::NZ }>,
        solution: &mut SVector<f64, { np10::NZ }>,
    ) -> Result<SolveSummary<f64>, DataError> {
        let mut summary = self.inner.solve(problem, warm_start, solution)?;
        if self.calls == self.fail_at {
            summary.status = Status::MaxIterations;
        }
        self.calls += 1;
        Ok(summary)
    }
}

impl FailOnce {
    /// The paper's solver settings; call `fail_at` (from 0) reported `MaxIterations`.
    pub fn new(fail_at: usize) -> Self {
        Self {
            inner: Box::new(ScorpioSolver10::new(scorpio::solver_settings())),
            calls: 0,
            fail_at,
        }
    }
}

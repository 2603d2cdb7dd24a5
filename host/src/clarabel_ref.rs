//! The Clarabel reference: the same [`QcqpProblem`] handed to Clarabel, returning [`QcqpResult`].
//!
//! Mapping to Clarabel's `A x + s = b, s ∈ K`:
//! - `A x = b`: zero-cone rows;
//! - `G x ≤ h` and each finite bound (`x_j ≤ u_j` as row `e_jᵀ`, `l_j ≤ x_j` as row `−e_jᵀ`):
//!   nonnegative-cone rows;
//! - `½‖Lᵀx‖² + qᵀx + r ≤ 0` with `L` of `k` columns: the second-order cone of dimension `k + 2`
//!   `(t, u₁, u₂) = (1 − r − qᵀx, √2 Lᵀx, 1 + r + qᵀx)`, `t ≥ ‖(u₁, u₂)‖`. Squaring,
//!   `t² − u₂² − ‖u₁‖² = −4(qᵀx + r) − 2‖Lᵀx‖² ≥ 0` is the constraint, and it forces `t ≥ 1`.
//!   As a second-order cone: `‖(2Fᵀx, 1 + gᵀx + r)‖ ≤ 1 − gᵀx − r` with `F = L/√2` (`½P = FFᵀ`).

use crate::qcqp::{QcqpProblem, QcqpResult};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use hmpc_core::qcqp::Status;

/// Clarabel settings for the reference: `tol` for gap and feasibility (Clarabel's default 1e-8),
/// everything else at Clarabel's defaults, quiet.
pub fn reference_settings(tol: f64) -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(tol)
        .tol_gap_rel(tol)
        .tol_feas(tol)
        .max_iter(200)
        .build()
        .unwrap_or_default()
}

/// Maps Clarabel's status to ours (reduced-accuracy certificates count as certificates;
/// time limit, lack of progress and callbacks as numerical errors).
pub fn map_status(status: SolverStatus) -> Status {
    match status {
        SolverStatus::Unsolved => Status::Unsolved,
        SolverStatus::Solved => Status::Solved,
        SolverStatus::AlmostSolved => Status::AlmostSolved,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            Status::PrimalInfeasible
        }
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => Status::DualInfeasible,
        SolverStatus::MaxIterations => Status::MaxIterations,
        SolverStatus::MaxTime
        | SolverStatus::NumericalError
        | SolverStatus::InsufficientProgress
        | SolverStatus::CallbackTerminated => Status::NumericalError,
    }
}

/// The problem in Clarabel's form: `(P upper triangle, q, A, b, cones)`.
#[allow(clippy::type_complexity)]
pub fn to_clarabel(
    problem: &QcqpProblem,
) -> (
    CscMatrix<f64>,
    Vec<f64>,
    CscMatrix<f64>,
    Vec<f64>,
    Vec<SupportedConeT<f64>>,
) {
    let n = problem.n;
    let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..n {
        for j in i..n {
            let v = problem.p[i * n + j];
            if v != 0.0 {
                pi.push(i);
                pj.push(j);
                pv.push(v);
            }
        }
    }
    let p = CscMatrix::new_from_triplets(n, n, pi, pj, pv);
    let (mut ai, mut aj, mut av) = (Vec::new(), Vec::new(), Vec::new());
    let mut b = Vec::new();
    let mut cones = Vec::new();
    let mut row = 0;
    let push_dense_row = |row: usize,
                          values: &[f64],
                          scale: f64,
                          ai: &mut Vec<usize>,
                          aj: &mut Vec<usize>,
                          av: &mut Vec<f64>| {
        for (j, v) in values.iter().enumerate() {
            if *v != 0.0 {
                ai.push(row);
                aj.push(j);
                av.push(scale * v);
            }
        }
    };
    let n_eq = problem.b.len();
    for i in 0..n_eq {
        push_dense_row(
            row,
            &problem.a[i * n..(i + 1) * n],
            1.0,
            &mut ai,
            &mut aj,
            &mut av,
        );
        b.push(problem.b[i]);
        row += 1;
    }
    if n_eq > 0 {
        cones.push(SupportedConeT::ZeroConeT(n_eq));
    }
    let start_nonneg = row;
    for i in 0..problem.h.len() {
        push_dense_row(
            row,
            &problem.g[i * n..(i + 1) * n],
            1.0,
            &mut ai,
            &mut aj,
            &mut av,
        );
        b.push(problem.h[i]);
        row += 1;
    }
    for j in 0..n {
        if problem.upper[j].is_finite() {
            ai.push(row);
            aj.push(j);
            av.push(1.0);
            b.push(problem.upper[j]);
            row += 1;
        }
        if problem.lower[j].is_finite() {
            ai.push(row);
            aj.push(j);
            av.push(-1.0);
            b.push(-problem.lower[j]);
            row += 1;
        }
    }
    if row > start_nonneg {
        cones.push(SupportedConeT::NonnegativeConeT(row - start_nonneg));
    }
    let sqrt2 = std::f64::consts::SQRT_2;
    for c in &problem.quadratic {
        // s = b − A x: t = (1 − r) − qᵀx, u₁ = 0 − (−√2 Lᵀ) x, u₂ = (1 + r) − (−qᵀ) x.
        push_dense_row(row, &c.q, 1.0, &mut ai, &mut aj, &mut av);
        b.push(1.0 - c.r);
        row += 1;
        for l in &c.l_cols {
            push_dense_row(row, l, -sqrt2, &mut ai, &mut aj, &mut av);
            b.push(0.0);
            row += 1;
        }
        push_dense_row(row, &c.q, -1.0, &mut ai, &mut aj, &mut av);
        b.push(1.0 + c.r);
        row += 1;
        cones.push(SupportedConeT::SecondOrderConeT(c.l_cols.len() + 2));
    }
    let a = CscMatrix::new_from_triplets(row, n, ai, aj, av);
    (p, problem.q.clone(), a, b, cones)
}

/// Solves with Clarabel (built fresh, as an MPC step would).
pub fn solve_clarabel(
    problem: &QcqpProblem,
    settings: DefaultSettings<f64>,
) -> Result<QcqpResult, String> {
    let (p, q, a, b, cones) = to_clarabel(problem);
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings)
        .map_err(|e| format!("clarabel: {e}"))?;
    solver.solve();
    let sol = &solver.solution;
    let status = map_status(sol.status);
    let objective = match status {
        Status::PrimalInfeasible => f64::INFINITY,
        Status::DualInfeasible => f64::NEG_INFINITY,
        _ => sol.obj_val,
    };
    // Quadratic multipliers: first minus last entry of each cone's dual.
    let mut quad_multipliers = Vec::new();
    let mut row = sol.z.len()
        - problem
            .quadratic
            .iter()
            .map(|c| c.l_cols.len() + 2)
            .sum::<usize>();
    for c in &problem.quadratic {
        let dim = c.l_cols.len() + 2;
        quad_multipliers.push(sol.z[row] - sol.z[row + dim - 1]);
        row += dim;
    }
    Ok(QcqpResult {
        solver: "clarabel",
        status,
        x: sol.x.clone(),
        objective,
        dual_objective: sol.obj_val_dual,
        gap: (sol.obj_val - sol.obj_val_dual).abs(),
        iterations: sol.iterations as usize,
        primal_residual: sol.r_prim,
        dual_residual: sol.r_dual,
        quad_multipliers,
        polished: false,
        active_set: false,
        newton_steps: 0,
    })
}

//! Active-set Newton on the KKT system, shared by the polish of an interior-point solution
//! ([`super::polish`]) and the active-set method tried before the iteration
//! ([`super::active_set`]): a working set of active constraints, the Newton (SQP) steps on it,
//! and the correction of the set after each step.
//!
//! Active bounds fix their variable; equalities, active rows of `G` and active quadratic
//! constraints (gradient rows `(P_i x + q_i)ᵀ`) form `C`. Each Newton step solves
//!
//! ```text
//! [ H_ff  C_fᵀ ] [dx_f]   [ −∇f_f − H_fF dx_F ]
//! [ C_f   0    ] [ ν   ] = [ −c(x) − C_F dx_F  ]      H = P + Σ_active λ_i P_i
//! ```
//!
//! (`f` free, `F` fixed variables) with the Cholesky + Schur complement of the interior-point
//! KKT system and iterative refinement against the unregularised matrix. The steps end when no
//! multiplier has the wrong sign, no constraint is violated and Newton has converged
//! ([`settle`]).

use super::kkt::{factor_schur, factored_solve, rank_update};
use super::linalg::{
    cholesky_in_place, copy, dot, fill, forward_solve_transposed, norm_inf, symv_upper,
};
use super::problem::Constraints;
use super::settings::Settings;
use nalgebra::RealField;

/// Newton steps (each with a new factorisation and a correction of the working set) of the
/// active-set method, which starts from the warm start's guess. Measured in f32: the
/// binding scenario's plans settle in 1–6 steps, its first (cold) plan in 11, the paper's
/// closed loop on the MCU in at most 7; twelve bounds added one per step do not fit
/// (`tests/tests/qcqp_active_set.rs`), and the interior point then solves the problem.
pub(crate) const ACTIVE_SET_STEPS: usize = 12;
/// Newton steps of the polish, which starts from the interior point's guess: over the
/// suite's problems 2,065 of 2,068 polishes settle within six (1,868 at the first), the other
/// three at the 10th–15th, not worth their factorisations.
#[cfg(feature = "polish")]
pub(crate) const POLISH_STEPS: usize = 6;

/// Buffers the polish and the active-set method borrow from the interior point's workspace
/// (free while they run).
pub(crate) struct WorkingSetScratch<'a, T> {
    /// Candidate point (`n`).
    pub x: &'a mut [T],
    /// Newton step, first the fixed part then the whole (`n`).
    pub dx: &'a mut [T],
    /// Right-hand side, then the free part of the step (`n`).
    pub rhs_x: &'a mut [T],
    /// Refinement residual and correction, and `H v` products (three n-vectors).
    pub err_x: &'a mut [T],
    /// See `err_x`.
    pub corr_x: &'a mut [T],
    /// See `err_x`.
    pub hv: &'a mut [T],
    /// Per variable: `0` free, `1` fixed at its upper bound, `−1` at its lower bound (`n`).
    pub fixed: &'a mut [T],
    /// Diagonal of `K₀`, then of its factor (`n`).
    pub kx_diag: &'a mut [T],
    /// Per conic row: `1` where the row of `G` (or the first row of the cone) is active (`m`).
    pub active: &'a mut [T],
    /// Multipliers of the rows of `C` (`m`, first `k` used).
    pub nu: &'a mut [T],
    /// Right-hand side of the `C` rows, refinement residual, correction (three m-vectors).
    pub ry: &'a mut [T],
    /// See `ry`.
    pub err_y: &'a mut [T],
    /// See `ry`.
    pub corr_y: &'a mut [T],
    /// Conic duals of the candidate (`m`).
    pub z: &'a mut [T],
    /// Conic slacks of the candidate, `b_c − A_c x` (`m`).
    pub s: &'a mut [T],
    /// `b_c` (`m`, filled by the iteration).
    pub bc: &'a [T],
    /// Gradients `P_i x + q_i` of the quadratic constraints (`n_quad × n`).
    pub grads: &'a mut [T],
    /// Multipliers `λ_i` of the quadratic constraints in `H` (`n_quad`).
    pub lam: &'a mut [T],
    /// `L⁻¹ C_fᵀ`, `n × k` row-major.
    pub v: &'a mut [T],
    /// Schur complement and its factor (`k × k`).
    pub schur: &'a mut [T],
    /// Its diagonal (`k`).
    pub schur_diag: &'a mut [T],
    /// Newton steps [`settle`] has taken with this scratch.
    pub newton_steps: usize,
}

/// KKT error measures of a point with its conic duals.
#[derive(Clone, Copy, Debug)]
pub(crate) struct KktError<T> {
    /// Largest violation of any constraint of the original problem.
    pub primal: T,
    /// `‖P x + q + A_cᵀ z‖∞`.
    pub dual: T,
    /// `|zᵀ s|` over the inequality and cone rows.
    pub gap: T,
    /// `½xᵀPx + qᵀx`.
    pub objective: T,
}

#[cfg(feature = "polish")]
impl<T: RealField + Copy> KktError<T> {
    /// One scaled number: the largest of the three, each relative to its problem scale.
    pub(crate) fn scaled(&self, bc_norm: T, q_norm: T) -> T {
        let one = T::one();
        (self.primal / (one + bc_norm))
            .max(self.dual / (one + q_norm))
            .max(self.gap / (one + self.objective.abs()))
    }
}

/// One row of `C`.
#[derive(Clone, Copy)]
enum Row {
    Eq(usize),
    Ineq(usize),
    Quad(usize),
}

/// Calls `f(r, row)` for the rows of `C` in order (equalities, active `G` rows, active cones)
/// and returns their number.
fn for_rows<T: RealField + Copy>(
    con: &Constraints<'_, T>,
    active: &[T],
    mut f: impl FnMut(usize, Row),
) -> usize {
    let d = con.dims;
    let mut r = 0;
    for i in 0..d.n_eq {
        f(r, Row::Eq(i));
        r += 1;
    }
    for i in 0..d.n_ineq {
        if active[d.ineq_start() + i] > T::zero() {
            f(r, Row::Ineq(i));
            r += 1;
        }
    }
    for i in 0..d.n_quad {
        if active[d.soc_start() + i * d.soc_dim()] > T::zero() {
            f(r, Row::Quad(i));
            r += 1;
        }
    }
    r
}

/// The gradient of a row of `C` (for a cone: `P_i x + q_i` as last filled in `grads`).
fn row_vector<'b, T: RealField + Copy>(
    con: &Constraints<'b, T>,
    grads: &'b [T],
    row: Row,
) -> &'b [T] {
    let n = con.dims.n;
    match row {
        Row::Eq(i) => &con.a[i * n..(i + 1) * n],
        Row::Ineq(i) => &con.g[i * n..(i + 1) * n],
        Row::Quad(i) => &grads[i * n..(i + 1) * n],
    }
}

/// `½‖L_iᵀx‖² + q_iᵀx + r_i`.
fn quad_value<T: RealField + Copy>(con: &Constraints<'_, T>, i: usize, x: &[T]) -> T {
    let mut sum = T::zero();
    for l in 0..con.dims.rank {
        let t = con.cone_dot(i, con.l_col(i, l), x);
        sum += t * t;
    }
    sum * nalgebra::convert(0.5) + con.cone_dot(i, con.q_quad(i), x) + con.quad_r[i]
}

/// The constraint value `c(x)` of a row (0 at an active solution).
fn row_value<T: RealField + Copy>(con: &Constraints<'_, T>, row: Row, x: &[T]) -> T {
    let n = con.dims.n;
    match row {
        Row::Eq(i) => dot(&con.a[i * n..(i + 1) * n], x) - con.b[i],
        Row::Ineq(i) => dot(&con.g[i * n..(i + 1) * n], x) - con.h[i],
        Row::Quad(i) => quad_value(con, i, x),
    }
}

/// Largest violation of any constraint at `x`.
pub(crate) fn max_violation<T: RealField + Copy>(con: &Constraints<'_, T>, x: &[T]) -> T {
    let d = con.dims;
    let mut worst = T::zero();
    let mut see = |v: T| {
        if v > worst || !v.is_finite() {
            worst = if v.is_finite() {
                v
            } else {
                T::one() / T::zero()
            };
        }
    };
    for i in 0..d.n_eq {
        see(row_value(con, Row::Eq(i), x).abs());
    }
    for i in 0..d.n_ineq {
        see(row_value(con, Row::Ineq(i), x));
    }
    for j in 0..d.n {
        if con.has_upper(j) {
            see(x[j] - con.upper[j]);
        }
        if con.has_lower(j) {
            see(con.lower[j] - x[j]);
        }
    }
    for i in 0..d.n_quad {
        see(quad_value(con, i, x));
    }
    worst
}

#[cfg(feature = "polish")]
/// The KKT error of `(x, z)`; fills `s` with `b_c − A_c x` and `r` (n) with `P x + q + A_cᵀ z`.
pub(crate) fn kkt_error<T: RealField + Copy>(
    p: &[T],
    con: &Constraints<'_, T>,
    bc: &[T],
    x: &[T],
    z: &[T],
    s: &mut [T],
    r: &mut [T],
) -> KktError<T> {
    let d = con.dims;
    let objective = objective(p, con, x, r);
    for i in 0..d.n {
        r[i] += con.q[i];
    }
    con.mul_t_add(z, r);
    con.mul(x, s);
    for i in 0..d.m() {
        s[i] = bc[i] - s[i];
    }
    KktError {
        primal: max_violation(con, x),
        dual: norm_inf(r),
        gap: complementarity_gap(con, z, s),
        objective,
    }
}

/// `½xᵀPx + qᵀx`, leaving `P x` in `px`.
fn objective<T: RealField + Copy>(p: &[T], con: &Constraints<'_, T>, x: &[T], px: &mut [T]) -> T {
    symv_upper(p, con.dims.n, x, px);
    dot(x, px) * nalgebra::convert(0.5) + dot(con.q, x)
}

/// `|zᵀ s|` over the inequality and cone rows.
fn complementarity_gap<T: RealField + Copy>(con: &Constraints<'_, T>, z: &[T], s: &[T]) -> T {
    let ne = con.dims.n_eq;
    dot(&z[ne..], &s[ne..]).abs()
}

/// `out = H v`, `H = P + Σ_active λ_i L_i L_iᵀ`.
fn hess_mul<T: RealField + Copy>(
    p: &[T],
    con: &Constraints<'_, T>,
    active: &[T],
    lam: &[T],
    v: &[T],
    out: &mut [T],
) {
    let d = con.dims;
    symv_upper(p, d.n, v, out);
    for i in 0..d.n_quad {
        if active[d.soc_start() + i * d.soc_dim()] > T::zero() {
            for l in 0..d.rank {
                let t = con.cone_dot(i, con.l_col(i, l), v);
                con.cone_axpy(i, lam[i] * t, con.l_col(i, l), out);
            }
        }
    }
}

/// Factors the active-set KKT matrix at the current `lam` (rows of `C` from `grads`);
/// returns the number of rows of `C`, or `None` on a breakdown.
fn factor<T: RealField + Copy>(
    p: &mut [T],
    con: &Constraints<'_, T>,
    settings: &Settings<T>,
    sc: &mut WorkingSetScratch<'_, T>,
) -> Option<usize> {
    let d = con.dims;
    let n = d.n;
    let mut p_scale = T::one();
    for i in 0..n {
        let free_i = sc.fixed[i] == T::zero();
        sc.kx_diag[i] = if free_i { p[i * n + i] } else { T::one() };
        p_scale = p_scale.max(p[i * n + i].abs());
        for j in 0..i {
            let free = free_i && sc.fixed[j] == T::zero();
            p[i * n + j] = if free { p[j * n + i] } else { T::zero() };
        }
    }
    for i in 0..d.n_quad {
        if sc.active[d.soc_start() + i * d.soc_dim()] > T::zero() && sc.lam[i] > T::zero() {
            let root = sc.lam[i].sqrt();
            for l in 0..d.rank {
                for (j, (c, li)) in sc.hv.iter_mut().zip(con.l_col(i, l)).enumerate() {
                    *c = if sc.fixed[j] == T::zero() {
                        root * *li
                    } else {
                        T::zero()
                    };
                }
                rank_update(p, sc.kx_diag, n, sc.hv, 1);
            }
        }
    }
    let reg = settings.static_reg * p_scale;
    for (dj, fj) in sc.kx_diag.iter_mut().zip(sc.fixed.iter()) {
        if *fj == T::zero() {
            *dj += reg;
        }
    }
    cholesky_in_place(
        p,
        sc.kx_diag,
        n,
        settings.dynamic_reg_threshold,
        settings.dynamic_reg,
    );
    // The number of rows first, then V = L⁻¹ C_fᵀ (n × k).
    let k = for_rows(con, sc.active, |_, _| {});
    {
        let (v, fixed, grads) = (&mut *sc.v, &*sc.fixed, &*sc.grads);
        for_rows(con, sc.active, |r, row| {
            let vec = row_vector(con, grads, row);
            for i in 0..n {
                v[i * k + r] = if fixed[i] == T::zero() {
                    vec[i]
                } else {
                    T::zero()
                };
            }
        });
    }
    forward_solve_transposed(p, sc.kx_diag, n, k, &mut sc.v[..k * n]);
    // S = V Vᵀ + ε (the ε keeps redundant rows factorable; refinement removes it).
    fill(&mut sc.schur_diag[..k], reg);
    factor_schur(sc.v, n, k, sc.schur, sc.schur_diag, settings);
    let finite = sc.kx_diag.iter().all(|v| v.is_finite())
        && sc.schur_diag[..k].iter().all(|v| v.is_finite());
    finite.then_some(k)
}

/// `err = rhs − [H_ff, C_fᵀ; C_f, 0] (dx, ν)` on the free variables and the rows of `C`.
fn residual<T: RealField + Copy>(
    p: &[T],
    con: &Constraints<'_, T>,
    sc: &mut WorkingSetScratch<'_, T>,
    dx: &[T],
    nu: &[T],
) {
    let n = con.dims.n;
    hess_mul(p, con, sc.active, sc.lam, dx, sc.err_x);
    {
        let (err_x, grads) = (&mut *sc.err_x, &*sc.grads);
        for_rows(con, sc.active, |r, row| {
            let vec = row_vector(con, grads, row);
            for i in 0..n {
                err_x[i] += nu[r] * vec[i];
            }
        });
    }
    for i in 0..n {
        sc.err_x[i] = if sc.fixed[i] == T::zero() {
            sc.rhs_x[i] - sc.err_x[i]
        } else {
            T::zero()
        };
    }
    let (err_y, ry, grads) = (&mut *sc.err_y, &*sc.ry, &*sc.grads);
    for_rows(con, sc.active, |r, row| {
        err_y[r] = ry[r] - dot(row_vector(con, grads, row), dx);
    });
}

/// One Newton step from `sc.x`: solves for the step (into `sc.dx`) and the multipliers
/// (`sc.nu`). Returns the number of rows of `C`, or `None` on a breakdown.
fn newton_step<T: RealField + Copy>(
    p: &mut [T],
    con: &Constraints<'_, T>,
    settings: &Settings<T>,
    sc: &mut WorkingSetScratch<'_, T>,
) -> Option<usize> {
    let d = con.dims;
    let n = d.n;
    // Gradients of the active cones at x.
    for i in 0..d.n_quad {
        if sc.active[d.soc_start() + i * d.soc_dim()] > T::zero() {
            let g = &mut sc.grads[i * n..(i + 1) * n];
            copy(con.q_quad(i), g);
            for l in 0..d.rank {
                let t = con.cone_dot(i, con.l_col(i, l), sc.x);
                con.cone_axpy(i, t, con.l_col(i, l), g);
            }
        }
    }
    // The fixed part of the step: onto the bounds.
    for j in 0..n {
        sc.dx[j] = if sc.fixed[j] > T::zero() {
            con.upper[j] - sc.x[j]
        } else if sc.fixed[j] < T::zero() {
            con.lower[j] - sc.x[j]
        } else {
            T::zero()
        };
    }
    // rhs_x = −(P x + q) − H dx_F on the free variables (no product when the fixed
    // variables are already on their bounds, as the MPC's slack is).
    symv_upper(p, n, sc.x, sc.rhs_x);
    if sc.dx.iter().any(|v| *v != T::zero()) {
        hess_mul(p, con, sc.active, sc.lam, sc.dx, sc.hv);
    } else {
        fill(sc.hv, T::zero());
    }
    for j in 0..n {
        sc.rhs_x[j] = if sc.fixed[j] == T::zero() {
            -(sc.rhs_x[j] + con.q[j] + sc.hv[j])
        } else {
            T::zero()
        };
    }
    {
        let (ry, x, dx, grads) = (&mut *sc.ry, &*sc.x, &*sc.dx, &*sc.grads);
        for_rows(con, sc.active, |r, row| {
            ry[r] = -row_value(con, row, x) - dot(row_vector(con, grads, row), dx);
        });
    }
    let k = factor(p, con, settings, sc)?;
    // Solve, then refine against the unregularised matrix (dx_f in `corr_x` meanwhile).
    copy(sc.rhs_x, sc.corr_x);
    factored_solve(
        p,
        sc.kx_diag,
        sc.v,
        sc.schur,
        sc.schur_diag,
        n,
        k,
        sc.corr_x,
        sc.ry,
        sc.nu,
    );
    // The same target as the interior point's refinement: a residual at it is rounding.
    let target =
        settings.refine_tolerance * (T::one() + norm_inf(sc.rhs_x).max(norm_inf(&sc.ry[..k])));
    let mut last = T::one() / T::zero();
    for _ in 0..settings.refine_steps.max(2) {
        let (dxf, nu) = (core::mem::take(&mut sc.corr_x), core::mem::take(&mut sc.nu));
        residual(p, con, sc, dxf, nu);
        sc.corr_x = dxf;
        sc.nu = nu;
        let err = norm_inf(sc.err_x).max(norm_inf(&sc.err_y[..k]));
        if !(err < last) || err <= target {
            break;
        }
        last = err;
        copy(sc.err_x, sc.hv);
        factored_solve(
            p,
            sc.kx_diag,
            sc.v,
            sc.schur,
            sc.schur_diag,
            n,
            k,
            sc.hv,
            sc.err_y,
            sc.corr_y,
        );
        for i in 0..n {
            sc.corr_x[i] += sc.hv[i];
        }
        for r in 0..k {
            sc.nu[r] += sc.corr_y[r];
        }
    }
    for j in 0..n {
        if sc.fixed[j] == T::zero() {
            sc.dx[j] = sc.corr_x[j];
        }
    }
    Some(k)
}

/// Fills the candidate's conic duals `sc.z` from the multipliers `sc.nu` of the last step
/// (bound duals from the stationarity residual on the fixed variables) and its slacks
/// `sc.s`; leaves the dual residual `P x + q + A_cᵀ z` in `sc.err_x`. Inequalities whose
/// multiplier has the most wrong sign (beyond `tol`) is dropped from the active set. Returns
/// 1 if one was, else 0, and the objective `½xᵀPx + qᵀx` (from the same `P x`).
fn candidate_duals<T: RealField + Copy>(
    p: &[T],
    con: &Constraints<'_, T>,
    sc: &mut WorkingSetScratch<'_, T>,
    tol: T,
) -> (usize, T) {
    let d = con.dims;
    let sd = d.soc_dim();
    fill(sc.z, T::zero());
    con.mul(sc.x, sc.s);
    for i in 0..d.m() {
        sc.s[i] = sc.bc[i] - sc.s[i];
    }
    let mut dropped = 0;
    {
        let (z, s, nu, wrong) = (&mut *sc.z, &*sc.s, &*sc.nu, &mut *sc.err_y);
        let half: T = nalgebra::convert(0.5);
        // How wrong each inequality's multiplier is (`−ν`) goes to `err_y` first (`for_rows`
        // reads `active`); the worst beyond `tol` is dropped below.
        fill(wrong, T::zero());
        for_rows(con, sc.active, |r, row| match row {
            Row::Eq(i) => z[i] = nu[r],
            Row::Ineq(i) => {
                wrong[d.ineq_start() + i] = -nu[r];
                z[d.ineq_start() + i] = nu[r].max(T::zero());
            }
            Row::Quad(i) => {
                // z = (λ/2)(s₀, −s₁.., −s_last): in the dual cone, complementary to s, and
                // with Bᵀz = λ(P_i x + q_i).
                let row = d.soc_start() + i * sd;
                wrong[row] = -nu[r];
                let c = half * nu[r].max(T::zero());
                z[row] = c * s[row];
                for j in 1..sd {
                    z[row + j] = -c * s[row + j];
                }
            }
        });
    }
    let objective = objective(p, con, sc.x, sc.err_x);
    for i in 0..d.n {
        sc.err_x[i] += con.q[i];
    }
    con.mul_t_add(sc.z, sc.err_x);
    // The most wrong-signed multiplier: (how wrong, conic row or n + variable).
    let mut worst: Option<(T, usize)> = None;
    let mut consider = |wrong: T, at: usize| {
        let worse = match worst {
            Some((w, _)) => wrong > w,
            None => true,
        };
        if wrong > tol && worse {
            worst = Some((wrong, at));
        }
    };
    for (row, wrong) in sc.err_y.iter().enumerate() {
        consider(*wrong, row);
    }
    for j in 0..d.n {
        let g = sc.err_x[j];
        if sc.fixed[j] > T::zero() {
            // Row x_j ≤ u_j enters A_cᵀz as +z_u.
            sc.z[d.upper_start() + j] = (-g).max(T::zero());
            sc.err_x[j] += sc.z[d.upper_start() + j];
            consider(g, d.m() + j);
        } else if sc.fixed[j] < T::zero() {
            sc.z[d.lower_start() + j] = g.max(T::zero());
            sc.err_x[j] -= sc.z[d.lower_start() + j];
            consider(-g, d.m() + j);
        }
    }
    // Drop only that one: the others' multipliers change once it is gone (dropping them all
    // at once cycles on degenerate problems, e.g. the MPC's hierarchy constraints).
    if let Some((_, at)) = worst {
        if at < d.m() {
            sc.active[at] = T::zero();
        } else {
            sc.fixed[at - d.m()] = T::zero();
        }
        dropped = 1;
    }
    (dropped, objective)
}

/// A constraint to add to the working set.
#[derive(Clone, Copy)]
enum Addition {
    /// The conic row (a row of `G`, or the first row of a cone).
    Row(usize),
    /// Variable `j` at its upper (`1`) or lower (`−1`) bound.
    Bound(usize, i8),
}

/// Adds inactive constraints the candidate violates by more than `tol` to the working set:
/// all of them (`all`), or only the most violated one. Returns how many were added.
fn add_violated<T: RealField + Copy>(
    con: &Constraints<'_, T>,
    sc: &mut WorkingSetScratch<'_, T>,
    tol: T,
    all: bool,
) -> usize {
    let d = con.dims;
    let mut added = 0;
    let mut worst: Option<(T, Addition)> = None;
    let mut see = |violation: T, what: Addition, sc: &mut WorkingSetScratch<'_, T>| {
        if !(violation > tol) {
            return;
        }
        if all {
            apply(sc, what);
            added += 1;
        } else if worst.is_none_or(|(w, _)| violation > w) {
            worst = Some((violation, what));
        }
    };
    for i in 0..d.n_ineq {
        let row = d.ineq_start() + i;
        if sc.active[row] == T::zero() {
            see(row_value(con, Row::Ineq(i), sc.x), Addition::Row(row), sc);
        }
    }
    for j in 0..d.n {
        if sc.fixed[j] == T::zero() {
            if con.has_upper(j) {
                see(sc.x[j] - con.upper[j], Addition::Bound(j, 1), sc);
            }
            if con.has_lower(j) {
                see(con.lower[j] - sc.x[j], Addition::Bound(j, -1), sc);
            }
        }
    }
    for i in 0..d.n_quad {
        let row = d.soc_start() + i * d.soc_dim();
        if sc.active[row] == T::zero() {
            see(quad_value(con, i, sc.x), Addition::Row(row), sc);
        }
    }
    if let Some((_, what)) = worst {
        apply(sc, what);
        added += 1;
    }
    added
}

/// Puts `what` into the working set.
fn apply<T: RealField + Copy>(sc: &mut WorkingSetScratch<'_, T>, what: Addition) {
    match what {
        Addition::Row(row) => sc.active[row] = T::one(),
        Addition::Bound(j, side) => {
            // A variable can be fixed only once (its upper and lower violations exclude
            // each other for lower ≤ upper).
            if sc.fixed[j] == T::zero() {
                sc.fixed[j] = if side > 0 { T::one() } else { -T::one() };
            }
        }
    }
}

/// Whether any cone is in the working set (else the KKT system is linear and one Newton step
/// solves it).
pub(crate) fn any_cone_active<T: RealField + Copy>(con: &Constraints<'_, T>, active: &[T]) -> bool {
    let d = con.dims;
    (0..d.n_quad).any(|i| active[d.soc_start() + i * d.soc_dim()] > T::zero())
}

/// Runs at most `steps` Newton steps from `x`, correcting the working set in `sc` after each,
/// until no multiplier has the wrong sign, no constraint is violated and either the step has
/// converged or the candidate's KKT error already satisfies `good_enough`
/// (`Some(Some(error))`, the candidate's [`candidate_error`]; the candidate in `sc.x`, `sc.z`,
/// `sc.s`, its dual residual in `sc.err_x`), the steps run out (`Some(None)`) or a
/// factorisation breaks down (`None`).
///
/// `good_enough` is the caller's acceptance test of the result (the active-set method's:
/// the interior point's `Solved` tolerances). With a cone in the working set, Newton's last
/// step otherwise only confirms convergence: it costs a factorisation and changes the point
/// by rounding. The polish passes `|_| false` and converges fully.
///
/// One step per correction, as a sequential-QP active-set method takes them, instead of
/// Newton to convergence on each guess: a guess that is corrected next is not worth
/// converging on. With no cone in the working set the system is linear and a step solves it
/// exactly, so there the two are the same.
#[allow(clippy::too_many_arguments)]
pub(crate) fn settle<T: RealField + Copy>(
    p: &mut [T],
    con: &Constraints<'_, T>,
    settings: &Settings<T>,
    x: &[T],
    sc: &mut WorkingSetScratch<'_, T>,
    add_all: bool,
    steps: usize,
    good_enough: impl Fn(&KktError<T>) -> bool,
) -> Option<Option<KktError<T>>> {
    let (bc_norm, q_norm) = (norm_inf(sc.bc), norm_inf(con.q));
    let tol_dual = settings.tol_dual_abs + settings.tol_dual_rel * q_norm;
    let tol_primal = settings.tol_primal_abs + settings.tol_primal_rel * bc_norm;
    let step_floor = T::default_epsilon().sqrt() * (T::one() + norm_inf(x));
    // Each step goes on from the last candidate: there the gradients of the constraints just
    // added are informative (at the centre of a ball they vanish).
    copy(x, sc.x);
    // The last step on the same working set (none after a correction).
    let mut last_step: Option<T> = None;
    for _ in 0..steps {
        sc.newton_steps += 1;
        newton_step(p, con, settings, sc)?;
        for j in 0..con.dims.n {
            sc.x[j] += sc.dx[j];
        }
        let (lam, nu) = (&mut *sc.lam, &*sc.nu);
        for_rows(con, sc.active, |r, row| {
            if let Row::Quad(i) = row {
                lam[i] = nu[r].max(T::zero());
            }
        });
        // Newton converges quadratically: after a step of √ε the error is at rounding, and a
        // step that did not halve the last one is rounding too (an ill-conditioned f32 system
        // stalls above √ε). The candidate is judged by the tolerances either way.
        let step = norm_inf(sc.dx);
        let stalled = last_step.is_some_and(|last| step + step > last);
        last_step = Some(step);
        let converged = !any_cone_active(con, sc.active) || !(step > step_floor) || stalled;
        // Correct the working set: a wrong-signed multiplier out, else violated constraints in.
        let (dropped, objective) = candidate_duals(p, con, sc, tol_dual);
        let added = if dropped == 0 {
            add_violated(con, sc, tol_primal, add_all)
        } else {
            0
        };
        super::trace!("active-set step {step:?}: dropped {dropped} added {added}");
        if dropped == 0 && added == 0 {
            let error = candidate_error(con, sc, objective);
            if converged || good_enough(&error) {
                return Some(Some(error));
            }
        } else {
            last_step = None;
        }
    }
    Some(None)
}

/// The KKT error of the settled candidate in `sc`.
fn candidate_error<T: RealField + Copy>(
    con: &Constraints<'_, T>,
    sc: &WorkingSetScratch<'_, T>,
    objective: T,
) -> KktError<T> {
    KktError {
        primal: max_violation(con, sc.x),
        dual: norm_inf(sc.err_x),
        gap: complementarity_gap(con, sc.z, sc.s),
        objective,
    }
}

/// Copies the candidate in `sc` to `(x, z, s)`.
pub(crate) fn take_candidate<T: RealField + Copy>(
    sc: &WorkingSetScratch<'_, T>,
    x: &mut [T],
    z: &mut [T],
    s: &mut [T],
) {
    copy(sc.x, x);
    copy(sc.z, z);
    copy(sc.s, s);
}

// Two attributes, not `cfg(all(test, …))`: cargo-mutants skips a module by `#[cfg(test)]` alone.
#[cfg(test)]
#[cfg(feature = "polish")]
mod tests {
    use super::{
        add_violated, any_cone_active, candidate_duals, factor, kkt_error, max_violation,
        newton_step, settle, KktError, WorkingSetScratch,
    };
    use crate::qcqp::dims::Dims;
    use crate::qcqp::problem::fixtures::{BoxedEquality, TwoCones};
    use crate::qcqp::problem::{Constraints, ProblemRef};
    use crate::qcqp::settings::Settings;

    /// Buffers for a [`WorkingSetScratch`] of a problem with `n ≤ 2`, `m ≤ 10`, at most two
    /// cones and two rows of `C`; `bc` is the problem's `b_c` ([`Self::for_problem`]).
    struct Buffers {
        n: [[f64; 2]; 8],
        m: [[f64; 10]; 7],
        bc: [f64; 10],
        grads: [f64; 4],
        lam: [f64; 2],
        v: [f64; 4],
        schur: [f64; 4],
        schur_diag: [f64; 2],
    }

    impl Buffers {
        fn new() -> Self {
            Self {
                n: [[0.0; 2]; 8],
                m: [[0.0; 10]; 7],
                bc: [0.0; 10],
                grads: [0.0; 4],
                lam: [0.0; 2],
                v: [0.0; 4],
                schur: [0.0; 4],
                schur_diag: [0.0; 2],
            }
        }

        /// Zeros, with `bc` the `b_c` of `con`.
        fn for_problem(con: &Constraints<'_, f64>) -> Self {
            let mut buffers = Self::new();
            con.conic_rhs(&mut buffers.bc[..con.dims.m()]);
            buffers
        }

        /// The scratch for `d`, every buffer cut to its length.
        fn scratch(&mut self, d: Dims) -> WorkingSetScratch<'_, f64> {
            let (n, m, k) = (d.n, d.m(), d.n_eq + d.n_ineq + d.n_quad);
            let [x, dx, rhs_x, err_x, corr_x, hv, fixed, kx_diag] = &mut self.n;
            let [active, nu, ry, err_y, corr_y, z, s] = &mut self.m;
            WorkingSetScratch {
                x: &mut x[..n],
                dx: &mut dx[..n],
                rhs_x: &mut rhs_x[..n],
                err_x: &mut err_x[..n],
                corr_x: &mut corr_x[..n],
                hv: &mut hv[..n],
                fixed: &mut fixed[..n],
                kx_diag: &mut kx_diag[..n],
                active: &mut active[..m],
                nu: &mut nu[..m],
                ry: &mut ry[..m],
                err_y: &mut err_y[..m],
                corr_y: &mut corr_y[..m],
                z: &mut z[..m],
                s: &mut s[..m],
                bc: &self.bc[..m],
                grads: &mut self.grads[..d.n_quad * n],
                lam: &mut self.lam[..d.n_quad],
                v: &mut self.v[..k * n],
                schur: &mut self.schur[..k * k],
                schur_diag: &mut self.schur_diag[..k],
                newton_steps: 0,
            }
        }
    }

    /// The static regularisation added to the free variables' diagonal is `static_reg` times
    /// `max(1, max_i |P_ii|)` (`Settings::static_reg`): with `P = diag(4, 1000)` and
    /// `static_reg = 1e-3`, 1, so the factor's diagonal is `(√5, √1001)`.
    #[test]
    fn the_static_regularisation_scales_with_the_largest_diagonal_entry() {
        let mut fixture = TwoCones::new();
        let mut problem = fixture.problem();
        let (p, con) = problem.split();
        (p[0], p[3]) = (4.0, 1000.0);
        let mut buffers = Buffers::new();
        let mut sc = buffers.scratch(TwoCones::DIMS);
        let settings = Settings::default().with_static_reg(1e-3);
        assert_eq!(factor(p, &con, &settings, &mut sc), Some(0));
        let squared = [sc.kx_diag[0] * sc.kx_diag[0], sc.kx_diag[1] * sc.kx_diag[1]];
        assert!((squared[0] - 5.0).abs() < 1e-12, "{squared:?}");
        assert!((squared[1] - 1001.0).abs() < 1e-9, "{squared:?}");
    }

    /// A factorisation whose diagonal overflows is a breakdown, also with no row in `C`: a
    /// finite `P₀₀ = f64::MAX` plus its regularisation `1e-12 · f64::MAX` is infinite.
    #[test]
    fn a_factorisation_that_overflows_is_a_breakdown() {
        let mut fixture = TwoCones::new();
        let mut problem = fixture.problem();
        let (p, con) = problem.split();
        p[0] = f64::MAX;
        let mut buffers = Buffers::new();
        let mut sc = buffers.scratch(TwoCones::DIMS);
        assert_eq!(newton_step(p, &con, &Settings::default(), &mut sc), None);
    }

    /// A Newton step's Hessian `H = P + Σ λ_i L_i L_iᵀ` sums over the working set's cones only,
    /// whatever multiplier an inactive cone carries (the polish gives every cone its `λ` from
    /// the interior point's duals and makes active only those above their slack). On
    /// `TwoCones` at `x = (0.2, 1)` with cone 1 active (`λ₁ = 2`) and cone 0 not (`λ₀ = 100`):
    /// `H = diag(1, 3)`, `C = ∇g₁ = (0, x₁)`, and the step solves
    /// `H dx + Cᵀν = −(P x + q)`, `C dx = −g₁(x) = 0.5`: `dx = (−0.7, 0.5)`, `ν = −2`. With
    /// cone 0's curvature in the factorisation (refinement against the right matrix cannot
    /// undo a factor 101 in its few steps) or in the residual the step is far off.
    #[test]
    fn a_newton_step_takes_the_curvature_of_the_active_cones_only() {
        let mut fixture = TwoCones::new();
        let mut problem = fixture.problem();
        let (p, con) = problem.split();
        let mut buffers = Buffers::new();
        let mut sc = buffers.scratch(TwoCones::DIMS);
        sc.x.copy_from_slice(&[0.2, 1.0]);
        let cone_head = |i: usize| TwoCones::DIMS.soc_start() + i * TwoCones::DIMS.soc_dim();
        sc.active[cone_head(1)] = 1.0;
        sc.lam.copy_from_slice(&[100.0, 2.0]);
        let rows = newton_step(p, &con, &Settings::default(), &mut sc);
        assert_eq!(rows, Some(1), "one row of C: cone 1");
        // To the refinement's target (1e-11 relative; the static regularisation of `C`'s block
        // leaves ~1e-12).
        assert!((sc.dx[0] + 0.7).abs() < 1e-10, "dx₀ {}", sc.dx[0]);
        assert!((sc.dx[1] - 0.5).abs() < 1e-10, "dx₁ {}", sc.dx[1]);
        assert!((sc.nu[0] + 2.0).abs() < 1e-10, "ν {}", sc.nu[0]);
    }

    /// The KKT error of a point and multipliers, every part computed by hand on the boxed
    /// equality (`P = diag(2, 3)`, `q = (1, −4)`, `x₀ + x₁ = 0.5`, `−1 ≤ x ≤ 1`; rows: the
    /// equality, the upper bounds `x_j ≤ 1`, the lower bounds `−x_j ≤ 1`). At `x = (0.5, −0.25)`
    /// with `z = (2; 0.5, 0; 0, 1.5)`: `P x = (1, −0.75)`, `A_cᵀ z = (2.5, 0.5)`, so the dual
    /// residual is `(4.5, −4.25)`; the slack `b_c − A_c x = (0.25; 0.5, 1.25; 1.5, 0.75)`; the
    /// gap over the bound rows `0.5 · 0.5 + 1.5 · 0.75`; the objective `½ xᵀP x + qᵀx`.
    #[test]
    fn the_kkt_error_is_the_residuals_gap_and_objective_of_the_point() {
        let mut fixture = BoxedEquality::new();
        let mut problem = fixture.problem();
        let (p, con) = problem.split();
        let bc = [0.5, 1.0, 1.0, 1.0, 1.0];
        let mut conic_rhs = [0.0; 5];
        con.conic_rhs(&mut conic_rhs);
        assert_eq!(conic_rhs, bc);
        let (x, z) = ([0.5, -0.25], [2.0, 0.5, 0.0, 0.0, 1.5]);
        let (mut s, mut r) = ([f64::NAN; 5], [f64::NAN; 2]);
        let e = kkt_error(p, &con, &bc, &x, &z, &mut s, &mut r);
        assert_eq!(r, [4.5, -4.25]);
        assert_eq!(s, [0.25, 0.5, 1.25, 1.5, 0.75]);
        assert_eq!(e.primal, 0.25, "the equality's violation");
        assert_eq!(e.dual, 4.5);
        assert_eq!(e.gap, 1.375);
        assert_eq!(e.objective, 0.34375 + 1.5);
    }

    /// The largest violation over the rows (`|A x − b|`, bounds), 0 at a feasible point, and
    /// infinite for a non-finite `x`.
    #[test]
    fn max_violation_is_the_largest_row_violation() {
        let mut fixture = BoxedEquality::new();
        let mut problem = fixture.problem();
        let (_, con) = problem.split();
        assert_eq!(max_violation(&con, &[0.25, 0.25]), 0.0);
        // The equality by 1.5, the upper bound of x₀ by 1.
        assert_eq!(max_violation(&con, &[2.0, 0.0]), 1.5);
        // The equality by 4.5, the lower bound of x₁ by 3.
        assert_eq!(max_violation(&con, &[0.0, -4.0]), 4.5);
        // The equality holds; x₀'s upper bound by 3.5, x₁'s lower bound by 3.
        assert_eq!(max_violation(&con, &[4.5, -4.0]), 3.5);
        assert_eq!(max_violation(&con, &[f64::NAN, 0.0]), f64::INFINITY);
    }

    /// Each of the three measures, when it is the largest, is divided by one plus its own
    /// scale (`‖b_c‖∞`, `‖q‖∞`, `|objective|`): scales far from 1 tell `1 + s` from `1 − s`,
    /// `1 · s` and a remainder.
    #[test]
    fn the_scaled_error_divides_each_measure_by_one_plus_its_scale() {
        let small = |dominant: usize| {
            let mut e = KktError {
                primal: 0.4,
                dual: 0.6,
                gap: 0.8,
                objective: -7.0,
            };
            match dominant {
                0 => e.primal = 8.0,
                1 => e.dual = 12.0,
                _ => e.gap = 16.0,
            }
            e
        };
        // bc_norm 3, q_norm 5, |objective| 7: the small ones scale to 0.1.
        assert_eq!(small(0).scaled(3.0, 5.0), 2.0);
        assert_eq!(small(1).scaled(3.0, 5.0), 2.0);
        assert_eq!(small(2).scaled(3.0, 5.0), 2.0);
        let none = KktError {
            primal: 0.4,
            dual: 0.6,
            gap: 0.8,
            objective: -7.0,
        };
        assert!((none.scaled(3.0_f64, 5.0) - 0.1).abs() < 1e-15);
    }

    /// Refinement stops at its first iterate within `refine_tolerance · (1 + ‖rhs‖∞)`
    /// (`Settings::refine_tolerance`). On `TwoCones` with no constraint in the working set
    /// and `static_reg = 0.5`, the factor is `1.5 I` against `H = I`: each refinement step cuts
    /// the residual to a third, `rhs / 3^k` after `k`, and from `x = 0` (`rhs = −q`, norm 0.5)
    /// the target `1e-3 · 1.5` is first met at `k = 6`, so `dx = −q (1 − 3⁻⁶)`.
    #[test]
    fn refinement_stops_at_the_first_step_within_its_target() {
        let mut fixture = TwoCones::new();
        let mut problem = fixture.problem();
        let (p, con) = problem.split();
        let mut buffers = Buffers::new();
        let mut sc = buffers.scratch(TwoCones::DIMS);
        let settings = Settings::default()
            .with_static_reg(0.5)
            .with_refine_tolerance(1e-3)
            .with_refine_steps(50);
        assert_eq!(newton_step(p, &con, &settings, &mut sc), Some(0));
        let kept = 1.0 - 1.0 / 729.0;
        assert!((sc.dx[0] + 0.5 * kept).abs() < 1e-12, "dx₀ {}", sc.dx[0]);
        assert!((sc.dx[1] - 0.5 * kept).abs() < 1e-12, "dx₁ {}", sc.dx[1]);
    }

    /// Refinement also stops where its residual stops decreasing: a variable without curvature
    /// (`P₀₀ = 0`, no constraint) leaves its residual `−q₀` whatever the step, so after the
    /// first correction the residual is the same and the solve ends there, with the step twice
    /// the regularised solve's (`2 · (−q₀) / static_reg`), not growing with every step allowed.
    #[test]
    fn refinement_stops_where_the_residual_stops_decreasing() {
        let mut fixture = TwoCones::new();
        let mut problem = fixture.problem();
        let (p, con) = problem.split();
        p[0] = 0.0;
        let mut buffers = Buffers::new();
        let mut sc = buffers.scratch(TwoCones::DIMS);
        let settings = Settings::default().with_refine_steps(10);
        assert_eq!(newton_step(p, &con, &settings, &mut sc), Some(0));
        let expected = 2.0 * -0.5 / settings.static_reg;
        assert!((sc.dx[0] / expected - 1.0).abs() < 1e-9, "dx₀ {}", sc.dx[0]);
        assert!((sc.dx[1] - 0.5).abs() < 1e-12, "dx₁ {}", sc.dx[1]);
    }

    /// `min ½‖x‖² + qᵀx` s.t. `x_j ≤ h_j` for each of two variables, as rows 0 and 1 of `G`
    /// (no bounds): `m = 6` (the four absent bound rows included).
    fn two_rows<'a>(p: &'a mut [f64; 4], q: &'a [f64; 2], h: &'a [f64; 2]) -> ProblemRef<'a, f64> {
        ProblemRef {
            dims: Dims {
                n: 2,
                n_eq: 0,
                n_ineq: 2,
                n_quad: 0,
                rank: 0,
            },
            p,
            q,
            a: &[],
            b: &[],
            g: &[1.0, 0.0, 0.0, 1.0],
            h,
            lower: &[f64::NEG_INFINITY; 2],
            upper: &[f64::INFINITY; 2],
            quad_l: &[],
            quad_q: &[],
            quad_r: &[],
        }
    }

    /// [`settle_from`] on `min ½‖x‖² + qᵀx` s.t. one quadratic constraint (rank 1, no
    /// bounds) `½ (Lᵀx)² + q_quadᵀx + r ≤ 0`, the cone in the working set from the start.
    fn settle_on_one_cone(
        q: &[f64; 2],
        quad_l: &[f64; 2],
        quad_q: &[f64; 2],
        quad_r: f64,
        start: &[f64; 2],
    ) -> (bool, [f64; 2], usize) {
        let mut p = [1.0, 0.0, 0.0, 1.0];
        let mut problem = ProblemRef {
            dims: Dims {
                n: 2,
                n_eq: 0,
                n_ineq: 0,
                n_quad: 1,
                rank: 1,
            },
            p: &mut p,
            q,
            a: &[],
            b: &[],
            g: &[],
            h: &[],
            lower: &[f64::NEG_INFINITY; 2],
            upper: &[f64::INFINITY; 2],
            quad_l,
            quad_q,
            quad_r: &[quad_r],
        };
        let head = problem.dims.soc_start();
        settle_from(&mut problem, start, &[head])
    }

    /// [`settle`] from `start` with the conic rows `working` in the working set (default
    /// settings, 12 steps, the most violated constraint added per step, no early acceptance):
    /// whether it settled, its point and the Newton steps it took.
    fn settle_from(
        problem: &mut ProblemRef<'_, f64>,
        start: &[f64; 2],
        working: &[usize],
    ) -> (bool, [f64; 2], usize) {
        let (p, con) = problem.split();
        let mut buffers = Buffers::for_problem(&con);
        let mut sc = buffers.scratch(con.dims);
        for row in working {
            sc.active[*row] = 1.0;
        }
        let result = settle(
            p,
            &con,
            &Settings::default(),
            start,
            &mut sc,
            false,
            12,
            |_| false,
        );
        (
            matches!(result, Some(Some(_))),
            [sc.x[0], sc.x[1]],
            sc.newton_steps,
        )
    }

    /// The violated inequalities join the working set: every one violated by more than `tol`
    /// (`all`), or only the most violated (the first on a tie); one violated by exactly `tol`
    /// does not. Returns how many joined.
    #[test]
    fn violated_inequalities_join_the_working_set() {
        let mut p = [1.0, 0.0, 0.0, 1.0];
        let mut problem = two_rows(&mut p, &[0.0; 2], &[1.0; 2]);
        let dims = problem.dims;
        let (_, con) = problem.split();
        // (x, tol, all, rows in the working set after).
        let cases = [
            ([1.5, 1.25], 0.1, true, [1.0, 1.0]),
            ([1.25, 1.5], 0.1, false, [0.0, 1.0]),
            ([1.5, 1.25], 0.1, false, [1.0, 0.0]),
            ([1.5, 1.5], 0.1, false, [1.0, 0.0]),
            ([1.5, 1.25], 0.5, true, [0.0, 0.0]),
        ];
        for (x, tol, all, active) in cases {
            let mut buffers = Buffers::new();
            let mut sc = buffers.scratch(dims);
            sc.x.copy_from_slice(&x);
            let added = add_violated(&con, &mut sc, tol, all);
            let joined = active.iter().filter(|a| **a > 0.0).count();
            assert_eq!(added, joined, "{x:?}, tol {tol}, all {all}");
            assert_eq!(sc.active[..2], active, "{x:?}, tol {tol}, all {all}");
        }
    }

    /// A violated bound fixes its variable on that side (`fixed = 1` at the upper bound, `−1`
    /// at the lower), a violated cone joins at its head row; `any_cone_active` then sees it.
    #[test]
    fn violated_bounds_and_cones_join_the_working_set() {
        let mut boxed = BoxedEquality::new();
        let mut problem = boxed.problem();
        let dims = problem.dims;
        let (_, con) = problem.split();
        for (x, fixed) in [([-1.5, 0.25], [-1.0, 0.0]), ([0.25, 1.5], [0.0, 1.0])] {
            let mut buffers = Buffers::new();
            let mut sc = buffers.scratch(dims);
            sc.x.copy_from_slice(&x);
            assert_eq!(add_violated(&con, &mut sc, 0.1, true), 1, "{x:?}");
            assert_eq!(sc.fixed, fixed, "{x:?}");
        }
        let mut cones = TwoCones::new();
        let mut problem = cones.problem();
        let d = problem.dims;
        let (_, con) = problem.split();
        let head = |i: usize| d.soc_start() + i * d.soc_dim();
        let mut buffers = Buffers::new();
        let mut sc = buffers.scratch(d);
        assert!(!any_cone_active(&con, sc.active));
        // ½ · 1.6² − 1 = 0.28: cone 1 violated, cone 0 and the bounds not.
        sc.x.copy_from_slice(&[0.5, 1.6]);
        sc.active[0] = 1.0;
        assert!(!any_cone_active(&con, sc.active), "a bound row is no cone");
        assert_eq!(
            add_violated(&con, &mut sc, 0.1, true),
            2,
            "cone 1 and x₁ ≤ 1"
        );
        for row in 0..d.m() {
            let expected = if row == 0 || row == head(1) { 1.0 } else { 0.0 };
            assert_eq!(sc.active[row], expected, "row {row}");
        }
        assert!(any_cone_active(&con, sc.active));
    }

    /// Settling keeps a multiplier wrong-signed by less than `tol_dual_abs + tol_dual_rel ·
    /// ‖q‖∞` and leaves out a constraint violated by less than `tol_primal_abs +
    /// tol_primal_rel · ‖b_c‖∞` (about 0.01 here: a large `q₁`, resp. `h₁`, sets the scale),
    /// so a row wrong by 1e-3 stays as it is: `x₀ ≤ 1` in the working set with the free
    /// minimiser at `x₀ = 0.999` (ν = −1e-3) keeps `x₀ = 1`; out of it, with the minimiser at
    /// 1.001, the point stays at 1.001.
    #[test]
    fn settling_tolerates_errors_within_the_scaled_tolerances() {
        // (q, h, x₀ ≤ h₀ in the working set at the start, x₀ settled).
        let cases = [
            ([-0.999, 1e6], [1.0, 1e6], true, 1.0),
            ([-1.001, 0.0], [1.0, 1e6], false, 1.001),
        ];
        for (q, h, row_in, settled) in cases {
            let mut p = [1.0, 0.0, 0.0, 1.0];
            let working: &[usize] = if row_in { &[0] } else { &[] };
            let (done, x, steps) = settle_from(&mut two_rows(&mut p, &q, &h), &[0.0; 2], working);
            assert!(done, "{q:?}: settled");
            assert!((x[0] - settled).abs() < 1e-9, "{q:?}: x₀ {}", x[0]);
            assert_eq!(steps, 1, "{q:?}: no correction");
        }
    }

    /// Newton on an active cone stops once a step is below `√ε · (1 + ‖x‖∞)` of the start
    /// `x`: on `½ x₁² ≤ 1` with the free minimiser beyond it (`q₁ = −5`; `x₁ = √2` at the
    /// solution) the steps shrink quadratically, and the floor's scale decides how many are
    /// taken: more from a start near 0 than from one with `x₀ = 10⁴` (`q₀ = −10⁴` keeps it).
    #[test]
    fn newton_on_a_cone_stops_below_the_step_floor() {
        let mut steps = [0; 2];
        for (start, count) in [[0.0, 0.5], [1e4, 0.5]].iter().zip(&mut steps) {
            let (done, x, taken) =
                settle_on_one_cone(&[-1e4, -5.0], &[0.0, 1.0], &[0.0; 2], -1.0, start);
            assert!(done, "{start:?}: settled");
            assert!((x[1] - 2f64.sqrt()).abs() < 1e-9, "{start:?}: x₁ {}", x[1]);
            *count = taken;
        }
        assert_eq!(steps, [6, 5]);
    }

    /// From the origin the step floor is `√ε` itself (the `1 +` of `√ε · (1 + ‖x‖∞)`), not 0:
    /// on `½ x₁² + x₁ − 1 ≤ 0` (boundary `x₁ = √3 − 1`, the free minimiser `x₁ = 5` beyond it)
    /// Newton stops at the fifth step, the first below `√ε`; with a floor of 0 it would go on
    /// to the seventh, where the step is rounding.
    #[test]
    fn from_the_origin_the_step_floor_is_root_epsilon() {
        let (done, x, steps) =
            settle_on_one_cone(&[0.0, -5.0], &[0.0, 1.0], &[0.0, 1.0], -1.0, &[0.0, 0.0]);
        assert!(done, "settled");
        assert!((x[1] - (3f64.sqrt() - 1.0)).abs() < 1e-9, "x₁ {}", x[1]);
        assert_eq!(steps, 5);
    }

    /// Newton goes on while its steps shrink: on a nearly linear cone whose boundary is near
    /// `x₁ = 10¹⁰` (`½ (10⁻⁶ x₁)² + x₁ − 10¹⁰ ≤ 0`), from `x₁ = 1`, the first steps are huge
    /// and each next one at most half the last; settling takes 5 steps and ends on the
    /// boundary (to 1e-10 relative), not at the first large step.
    #[test]
    fn newton_goes_on_while_its_steps_shrink() {
        let (done, x, steps) =
            settle_on_one_cone(&[0.0, -2e10], &[0.0, 1e-6], &[0.0, 1.0], -1e10, &[0.0, 1.0]);
        assert!(done, "settled after {steps} steps");
        let g = 0.5 * (1e-6 * x[1]) * (1e-6 * x[1]) + x[1] - 1e10;
        assert!(g.abs() < 1e-10 * 1e10, "g(x) {g:e}, x₁ {}", x[1]);
        assert_eq!(steps, 5);
    }

    /// Newton stops at a step that does not halve the last one: on a degenerate cone,
    /// `½ x₁² ≤ 0` (its gradient vanishes at its only feasible point `x₁ = 0`; `q₁ = −1` pulls
    /// away from it), Newton converges only linearly, each step half the last up to the
    /// solve's rounding, far above the step floor: the second to fourth come out a hair below
    /// half the last, the fifth a hair above, and settling ends there. Without the stall test
    /// the 12 steps run out; with only an exact half counted as a stall (`==`) as well.
    #[test]
    fn newton_stops_where_a_step_does_not_halve_the_last() {
        let (done, x, steps) =
            settle_on_one_cone(&[0.0, -1.0], &[0.0, 1.0], &[0.0; 2], 0.0, &[0.0, 1.0]);
        assert!(done, "settled");
        assert_eq!(steps, 5);
        assert!((x[1] - 1.0 / 32.0).abs() < 1e-9, "x₁ {}", x[1]);
    }

    /// The candidate's duals drop the inequality whose multiplier is the most wrong-signed
    /// beyond `tol` (one per call, the first on a tie), give the others `z = max(ν, 0)` and
    /// keep a multiplier wrong by no more than `tol`. `x ≤ 1` for each of two variables (rows
    /// 0 and 1 of `G`), both in the working set.
    #[test]
    fn the_most_wrong_signed_inequality_is_dropped() {
        let mut p = [1.0, 0.0, 0.0, 1.0];
        let mut problem = two_rows(&mut p, &[0.0; 2], &[1.0; 2]);
        let dims = problem.dims;
        let (p, con) = problem.split();
        let tol = 0.1;
        // (ν, the row dropped, z of the two rows after).
        let cases = [
            ([-1.0, -3.0], Some(1), [0.0, 0.0]),
            ([-3.0, -1.0], Some(0), [0.0, 0.0]),
            ([-0.05, 2.0], None, [0.0, 2.0]),
            ([0.5, -0.2], Some(1), [0.5, 0.0]),
            // On a tie, the first row; wrong by exactly `tol`, kept.
            ([-2.0, -2.0], Some(0), [0.0, 0.0]),
            ([-0.1, 0.5], None, [0.0, 0.5]),
        ];
        for (nu, drop, z) in cases {
            let mut buffers = Buffers::for_problem(&con);
            let mut sc = buffers.scratch(dims);
            sc.x.copy_from_slice(&[1.0, 1.0]);
            sc.active[..2].copy_from_slice(&[1.0, 1.0]);
            sc.nu[..2].copy_from_slice(&nu);
            let (dropped, _) = candidate_duals(p, &con, &mut sc, tol);
            assert_eq!(dropped, usize::from(drop.is_some()), "{nu:?}");
            for row in 0..2 {
                let kept = if drop == Some(row) { 0.0 } else { 1.0 };
                assert_eq!(sc.active[row], kept, "{nu:?}: row {row} in the working set");
            }
            assert_eq!(sc.z[..2], z, "{nu:?}");
        }
    }

    /// The same for the quadratic constraints: of `TwoCones`' two cones, both in the working
    /// set, the one whose `ν` is wrong-signed beyond `tol` is dropped, and a kept one gets
    /// `z = (ν/2)(s₀, −s₁, −s₂)` on its rows.
    #[test]
    fn the_most_wrong_signed_cone_is_dropped() {
        let mut fixture = TwoCones::new();
        let mut problem = fixture.problem();
        let (p, con) = problem.split();
        let d = TwoCones::DIMS;
        let head = |i: usize| d.soc_start() + i * d.soc_dim();
        for (nu, drop) in [([-1.0, 2.0], Some(0)), ([2.0, -0.05], None)] {
            let mut buffers = Buffers::for_problem(&con);
            let mut sc = buffers.scratch(d);
            sc.x.copy_from_slice(&[0.5, -0.5]);
            sc.active[head(0)] = 1.0;
            sc.active[head(1)] = 1.0;
            sc.nu[..2].copy_from_slice(&nu);
            let (dropped, _) = candidate_duals(p, &con, &mut sc, 0.1);
            assert_eq!(dropped, usize::from(drop.is_some()), "{nu:?}");
            for i in 0..2 {
                let kept = if drop == Some(i) { 0.0 } else { 1.0 };
                assert_eq!(
                    sc.active[head(i)],
                    kept,
                    "{nu:?}: cone {i} in the working set"
                );
                let c = 0.5 * nu[i].max(0.0);
                let row = head(i);
                let expected = [c * sc.s[row], -c * sc.s[row + 1], -c * sc.s[row + 2]];
                assert_eq!(sc.z[row..row + 3], expected, "{nu:?}: z of cone {i}");
            }
        }
    }
}

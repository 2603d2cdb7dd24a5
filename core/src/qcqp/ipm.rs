//! The primal–dual interior-point iteration (homogeneous self-dual embedding, Mehrotra
//! predictor–corrector), written against [`KktSystem`].
//!
//! Conic form: minimise `½xᵀPx + qᵀx` s.t. `A_c x + s = b_c`, `s ∈ K`. The embedding adds
//! `τ, κ ≥ 0` and drives
//!
//! ```text
//! r_x = P x + A_cᵀ z + q τ,   r_z = A_c x + s − b_c τ,   r_τ = qᵀx + b_cᵀz + κ + xᵀPx/τ
//! ```
//!
//! to zero with `s ∘ z → 0`, `τ κ → 0`. A solution has `τ > 0` (then `x/τ` solves the problem);
//! `τ → 0, κ > 0` yields an infeasibility certificate. Each iteration solves the KKT system twice
//! with the same factorisation plus once for the `τ` direction (`[−q; b_c]`).

use super::cones::{
    complementarity, compute_scaling, jordan_div, jordan_mul, max_step, shift_into_interior,
    sub_identity, w_mul, Scaling,
};
use super::dims::Dims;
use super::dims::{K_VECTORS, M_VECTORS, N_VECTORS, Q_VECTORS};
use super::kkt::{DenseKkt, KktSystem, KKT_M_VECTORS};
use super::linalg::{copy, dot, fill, is_nan, norm_inf, symv_upper};
#[cfg(feature = "active-set")]
use super::polish;
use super::problem::{Constraints, ProblemRef};
use super::settings::Settings;
use super::status::{DataError, Info, Status};
use super::workspace::Workspace;
use nalgebra::RealField;

/// Where the iteration starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Start {
    /// From the solution of a regularised equality-constrained least-squares system
    /// (ignores the workspace contents).
    #[default]
    Cold,
    /// From the primal point in the workspace (`x`), e.g. the shifted previous solution;
    /// slacks are recomputed and pushed into the cone interior, duals start at 1.
    WarmPrimal,
    /// From the primal point and the conic duals in the workspace (`x`, `z`), both pushed into
    /// the interior.
    WarmPrimalDual,
}

fn c<T: RealField + Copy>(v: f64) -> T {
    nalgebra::convert(v)
}

/// Solves the problem with the dense KKT solver. The solution (or certificate) is left in the
/// workspace; `P` is restored (its strict lower triangle mirrors the upper one) on return.
pub fn solve<T: RealField + Copy>(
    problem: &mut ProblemRef<'_, T>,
    workspace: &mut Workspace<'_, T>,
    settings: &Settings<T>,
    start: Start,
) -> Result<Info<T>, DataError> {
    problem.validate()?;
    if workspace.dims != problem.dims {
        return Err(DataError::Length {
            field: "workspace (dimensions differ from the problem's)",
            expected: problem.dims.workspace_len(),
        });
    }
    let d = problem.dims;
    let (n, m, k, nq) = (d.n, d.m(), d.k(), d.n_quad);
    let (p, con) = problem.split();
    let mut rest: &mut [T] = &mut *workspace.buf;
    let vectors_n = next(&mut rest, 8 * n);
    let kx_diag = next(&mut rest, n);
    let scratch_n = next(&mut rest, (N_VECTORS - 9) * n);
    let vectors_m = next(&mut rest, (M_VECTORS - KKT_M_VECTORS) * m);
    let scratch_m = next(&mut rest, KKT_M_VECTORS * m);
    let kvec = next(&mut rest, K_VECTORS * k);
    let v = next(&mut rest, k * n);
    let schur = next(&mut rest, k * k);
    let u = next(&mut rest, nq * n);
    let qvec = next(&mut rest, (Q_VECTORS - 1) * nq);
    let eta = next(&mut rest, nq);
    let mut kkt = DenseKkt {
        kx_diag,
        scratch_n,
        scratch_m,
        v,
        schur,
        kvec,
        u,
        qvec,
    };
    let mut vectors = Vectors::carve(d, vectors_n, vectors_m, eta);
    #[cfg(feature = "active-set")]
    let early = if settings.active_set {
        active_set_first(p, &con, &mut vectors, &mut kkt, settings, start)
    } else {
        None
    };
    #[cfg(not(feature = "active-set"))]
    let early: Option<Info<T>> = None;
    let info = if let Some(info) = early {
        info
    } else {
        let info = iterate(p, &con, &mut vectors, &mut kkt, settings, start);
        #[cfg(feature = "polish")]
        let info = {
            let mut info = info;
            let polishable = info.status.has_solution()
                || matches!(info.status, Status::NumericalError | Status::MaxIterations);
            if settings.polish && polishable {
                polish_solution(p, &con, &mut vectors, &mut kkt, settings, &mut info);
            }
            info
        };
        info
    };
    // Give P back whole: mirror the upper triangle over the scratch lower one.
    for i in 0..n {
        for j in 0..i {
            p[i * n + j] = p[j * n + i];
        }
    }
    Ok(info)
}

#[cfg(feature = "active-set")]
/// The polish's and the active-set method's buffers: the iteration's vectors and the KKT
/// solver's, which both are free of while they run.
fn polish_scratch<'b, T: RealField + Copy>(
    dims: Dims,
    vec: &'b mut Vectors<'_, T>,
    kkt: &'b mut DenseKkt<'_, T>,
) -> polish::PolishScratch<'b, T> {
    let (n, m) = (dims.n, dims.m());
    let (mut spare_n, mut spare_m): (&mut [T], &mut [T]) = (kkt.scratch_n, kkt.scratch_m);
    let (fixed, hv) = (next(&mut spare_n, n), next(&mut spare_n, n));
    let (corr_y, active) = (next(&mut spare_m, m), next(&mut spare_m, m));
    let (mut qvec, mut kvec): (&mut [T], &mut [T]) = (kkt.qvec, kkt.kvec);
    let lam = next(&mut qvec, dims.n_quad);
    let schur_diag = next(&mut kvec, dims.k());
    polish::PolishScratch {
        x: &mut *vec.x1,
        dx: &mut *vec.dx,
        rhs_x: &mut *vec.rhs_x,
        err_x: &mut *vec.rx,
        corr_x: &mut *vec.px,
        hv,
        fixed,
        kx_diag: kkt.kx_diag,
        active,
        nu: &mut *vec.z1,
        ry: &mut *vec.z2,
        err_y: &mut *vec.dz,
        corr_y,
        z: &mut *vec.ds,
        s: &mut *vec.d_s,
        bc: &*vec.bc,
        grads: kkt.u,
        lam,
        v: kkt.v,
        schur: kkt.schur,
        schur_diag,
    }
}

#[cfg(feature = "active-set")]
/// Runs `f` on the iterate `(x, z, s)` and the [`polish_scratch`] carved from the rest of
/// `vec` and `kkt` (the iterate is lent out while the scratch borrows its neighbours).
fn with_polish_scratch<T: RealField + Copy, R>(
    dims: Dims,
    vec: &mut Vectors<'_, T>,
    kkt: &mut DenseKkt<'_, T>,
    f: impl FnOnce(&mut [T], &mut [T], &mut [T], &mut polish::PolishScratch<'_, T>) -> R,
) -> R {
    let (x, z, s) = (
        core::mem::take(&mut vec.x),
        core::mem::take(&mut vec.z),
        core::mem::take(&mut vec.s),
    );
    let out = f(x, z, s, &mut polish_scratch(dims, vec, kkt));
    vec.x = x;
    vec.z = z;
    vec.s = s;
    out
}

#[cfg(feature = "active-set")]
/// Whether a point with KKT error `e` meets the stopping tolerances (`reduced`: all `t`).
fn meets_tolerances<T: RealField + Copy>(
    settings: &Settings<T>,
    reduced: Option<T>,
    e: &polish::KktError<T>,
    bc_norm: T,
    q_norm: T,
) -> bool {
    let (pa, pr, da, dr, ga, gr) = tolerances(settings, reduced);
    e.primal <= pa + pr * bc_norm
        && e.dual <= da + dr * q_norm
        && (e.gap <= ga || e.gap <= gr * e.objective.abs())
}

#[cfg(feature = "active-set")]
/// The active-set method before the iteration ([`Settings::active_set`]): from `x` in the
/// workspace for a warm start, zeros for a cold one. If it finds a point meeting the
/// `Solved` tolerances, leaves it in `vec` and returns its `Info`; otherwise `vec.x` and
/// `vec.z` are as they were (the iteration's start).
fn active_set_first<T: RealField + Copy>(
    p: &mut [T],
    con: &Constraints<'_, T>,
    vec: &mut Vectors<'_, T>,
    kkt: &mut DenseKkt<'_, T>,
    settings: &Settings<T>,
    start: Start,
) -> Option<Info<T>> {
    con.conic_rhs(vec.bc);
    if start == Start::Cold {
        fill(vec.x, T::zero());
    }
    let (bc_norm, q_norm) = (norm_inf(vec.bc), norm_inf(con.q));
    let accept = |e: &polish::KktError<T>| meets_tolerances(settings, None, e, bc_norm, q_norm);
    let e = with_polish_scratch(con.dims, vec, kkt, |x, z, s, sc| {
        polish::active_set_solve(p, con, settings, x, z, s, sc, accept)
    })?;
    Some(Info {
        status: Status::Solved,
        iterations: 0,
        objective: e.objective,
        dual_objective: e.objective - e.gap,
        primal_residual: e.primal,
        dual_residual: e.dual,
        gap: e.gap,
        mu: T::zero(),
        regularized_pivots: 0,
        polished: false,
        active_set: true,
    })
}

#[cfg(feature = "polish")]
/// Runs [`polish::polish`] on the point in `vec` (a solution, or where the iteration broke
/// down or ran out of iterations) with the iteration's spare buffers and, if it took, updates
/// `info`: the status becomes `Solved` when the polished point meets the tolerances, else
/// `AlmostSolved` when it meets `reduced_tol`.
fn polish_solution<T: RealField + Copy>(
    p: &mut [T],
    con: &Constraints<'_, T>,
    vec: &mut Vectors<'_, T>,
    kkt: &mut DenseKkt<'_, T>,
    settings: &Settings<T>,
    info: &mut Info<T>,
) {
    let (after, bc_norm, q_norm) = with_polish_scratch(con.dims, vec, kkt, |x, z, s, sc| {
        let before = polish::kkt_error(p, con, sc.bc, x, z, sc.s, sc.err_x);
        let after = polish::polish(p, con, settings, x, z, s, before, sc);
        (after, norm_inf(sc.bc), norm_inf(con.q))
    });
    let Some(after) = after else {
        return;
    };
    if meets_tolerances(settings, None, &after, bc_norm, q_norm) {
        info.status = Status::Solved;
    } else if info.status != Status::Solved
        && meets_tolerances(
            settings,
            Some(settings.reduced_tol),
            &after,
            bc_norm,
            q_norm,
        )
    {
        info.status = Status::AlmostSolved;
    }
    info.polished = true;
    info.objective = after.objective;
    info.dual_objective = after.objective - after.gap;
    info.primal_residual = after.primal;
    info.dual_residual = after.dual;
    info.gap = after.gap;
}

/// The iteration's named vectors.
struct Vectors<'a, T> {
    x: &'a mut [T],
    x1: &'a mut [T],
    x2: &'a mut [T],
    dx: &'a mut [T],
    rx: &'a mut [T],
    rhs_x: &'a mut [T],
    px: &'a mut [T],
    tmp_n: &'a mut [T],
    z: &'a mut [T],
    s: &'a mut [T],
    bc: &'a mut [T],
    rz: &'a mut [T],
    lambda: &'a mut [T],
    w: &'a mut [T],
    z1: &'a mut [T],
    z2: &'a mut [T],
    dz: &'a mut [T],
    ds: &'a mut [T],
    d_s: &'a mut [T],
    rhs_z: &'a mut [T],
    tmp_a: &'a mut [T],
    tmp_b: &'a mut [T],
    eta: &'a mut [T],
}

fn next<'a, T>(rest: &mut &'a mut [T], len: usize) -> &'a mut [T] {
    let whole = core::mem::take(rest);
    let (head, tail) = whole.split_at_mut(len.min(whole.len()));
    *rest = tail;
    head
}

impl<'a, T> Vectors<'a, T> {
    fn carve(d: Dims, mut nv: &'a mut [T], mut mv: &'a mut [T], eta: &'a mut [T]) -> Self {
        let (n, m) = (d.n, d.m());
        Vectors {
            x: next(&mut nv, n),
            x1: next(&mut nv, n),
            x2: next(&mut nv, n),
            dx: next(&mut nv, n),
            rx: next(&mut nv, n),
            rhs_x: next(&mut nv, n),
            px: next(&mut nv, n),
            tmp_n: next(&mut nv, n),
            z: next(&mut mv, m),
            s: next(&mut mv, m),
            bc: next(&mut mv, m),
            rz: next(&mut mv, m),
            lambda: next(&mut mv, m),
            w: next(&mut mv, m),
            z1: next(&mut mv, m),
            z2: next(&mut mv, m),
            dz: next(&mut mv, m),
            ds: next(&mut mv, m),
            d_s: next(&mut mv, m),
            rhs_z: next(&mut mv, m),
            tmp_a: next(&mut mv, m),
            tmp_b: next(&mut mv, m),
            eta,
        }
    }
}

/// Residuals and objective values of the current iterate.
#[derive(Clone, Copy)]
struct Measures<T> {
    r_tau: T,
    mu: T,
    pobj: T,
    dobj: T,
    pres: T,
    dres: T,
    pres_scale: T,
    dres_scale: T,
    qx: T,
    bz: T,
    norm_atz: T,
    norm_ax_s: T,
    norm_x: T,
    norm_z: T,
    norm_px: T,
}

/// The stopping tolerances (primal abs, rel, dual abs, rel, gap abs, rel): the settings', or
/// all `t` for `Some(t)`.
fn tolerances<T: RealField + Copy>(st: &Settings<T>, reduced: Option<T>) -> (T, T, T, T, T, T) {
    match reduced {
        Some(t) => (t, t, t, t, t, t),
        None => (
            st.tol_primal_abs,
            st.tol_primal_rel,
            st.tol_dual_abs,
            st.tol_dual_rel,
            st.tol_gap_abs,
            st.tol_gap_rel,
        ),
    }
}

/// Conditions that end the iteration, at tolerance `tol` (or the individual settings if `None`).
fn converged<T: RealField + Copy>(mm: &Measures<T>, st: &Settings<T>, reduced: Option<T>) -> bool {
    let (pa, pr, da, dr, ga, gr) = tolerances(st, reduced);
    let gap = (mm.pobj - mm.dobj).abs();
    let gap_scale = mm.pobj.abs().min(mm.dobj.abs());
    mm.pres <= pa + pr * mm.pres_scale
        && mm.dres <= da + dr * mm.dres_scale
        && (gap <= ga || gap <= gr * gap_scale)
}

fn primal_infeasible<T: RealField + Copy>(
    mm: &Measures<T>,
    st: &Settings<T>,
    reduced: Option<T>,
) -> bool {
    let (abs, rel) = reduced.map_or((st.tol_infeasible_abs, st.tol_infeasible_rel), |t| (t, t));
    mm.bz < T::zero() && -mm.bz >= abs * mm.norm_z && mm.norm_atz <= rel * -mm.bz
}

/// A certificate of unboundedness: a direction `x` with `qᵀx < 0`, `Ax + s = 0` (s in the
/// cone) and `Px = 0`. `Px = 0` is judged against `P`'s own size (`‖Px‖ ≤ rel ‖P‖ ‖x‖`): against
/// `|qᵀx|` alone, an ordinary iterate near `x = −P⁻¹q` passed once `‖q‖ ≫ ‖P‖ / rel`, and a
/// strictly convex problem with a large gradient was declared unbounded (f32, `rel = 1e-4`).
fn dual_infeasible<T: RealField + Copy>(
    mm: &Measures<T>,
    st: &Settings<T>,
    px_norm: T,
    norm_p: T,
    reduced: Option<T>,
) -> bool {
    let (abs, rel) = reduced.map_or((st.tol_infeasible_abs, st.tol_infeasible_rel), |t| (t, t));
    mm.qx < T::zero()
        && -mm.qx >= abs * mm.norm_x
        && px_norm <= rel * -mm.qx
        && px_norm <= rel * norm_p * mm.norm_x
        && mm.norm_ax_s <= rel * -mm.qx
}

struct State<T> {
    tau: T,
    kappa: T,
    /// `‖b_c‖∞`, `‖q‖∞` and `‖P‖∞` (largest entry), fixed for the solve.
    norm_bc: T,
    norm_q: T,
    norm_p: T,
}

/// `max(best, |x|)` with [`norm_inf`]'s NaN propagation (a NaN `x` sticks).
#[inline]
fn max_abs<T: RealField + Copy>(best: T, x: T) -> T {
    let a = x.abs();
    if a > best || is_nan(a) {
        a
    } else {
        best
    }
}

/// Residuals, objectives and norms at the current iterate (fills `px`, `rx`, `rz`, `tmp_n`, `tmp_a`).
fn measure<T: RealField + Copy>(
    p: &[T],
    con: &Constraints<'_, T>,
    vec: &mut Vectors<'_, T>,
    st: &State<T>,
    nu: usize,
) -> Measures<T> {
    let d = con.dims;
    let (tau, kappa) = (st.tau, st.kappa);
    let half = c::<T>(0.5);
    symv_upper(p, d.n, vec.x, vec.px);
    // A_cᵀ z and r_x, with their norms in the same pass.
    fill(vec.tmp_n, T::zero());
    con.mul_t_add(vec.z, vec.tmp_n);
    let (mut norm_rx, mut norm_px, mut norm_atz, mut norm_x) =
        (T::zero(), T::zero(), T::zero(), T::zero());
    for i in 0..d.n {
        vec.rx[i] = vec.px[i] + vec.tmp_n[i] + con.q[i] * tau;
        norm_rx = max_abs(norm_rx, vec.rx[i]);
        norm_px = max_abs(norm_px, vec.px[i]);
        norm_atz = max_abs(norm_atz, vec.tmp_n[i]);
        norm_x = max_abs(norm_x, vec.x[i]);
    }
    // A_c x and r_z.
    con.mul(vec.x, vec.tmp_a);
    let (mut norm_ax, mut norm_ax_s, mut norm_rz, mut norm_s, mut norm_z) =
        (T::zero(), T::zero(), T::zero(), T::zero(), T::zero());
    for i in 0..d.m() {
        let ax_s = vec.tmp_a[i] + vec.s[i];
        norm_ax = max_abs(norm_ax, vec.tmp_a[i]);
        norm_ax_s = norm_ax_s.max(ax_s.abs());
        vec.rz[i] = ax_s - vec.bc[i] * tau;
        norm_rz = max_abs(norm_rz, vec.rz[i]);
        norm_s = max_abs(norm_s, vec.s[i]);
        norm_z = max_abs(norm_z, vec.z[i]);
    }
    let xpx = dot(vec.x, vec.px);
    let qx = dot(con.q, vec.x);
    let bz = dot(vec.bc, vec.z);
    let r_tau = qx + bz + kappa + xpx / tau;
    let mu = (complementarity(con, vec.s, vec.z) + tau * kappa) / c::<T>((nu + 1) as f64);
    let pobj = (half * xpx / tau + qx) / tau;
    let dobj = (-half * xpx / tau - bz) / tau;
    Measures {
        r_tau,
        mu,
        pobj,
        dobj,
        pres: norm_rz / tau,
        dres: norm_rx / tau,
        pres_scale: st.norm_bc.max(norm_ax / tau).max(norm_s / tau),
        dres_scale: st.norm_q.max(norm_px / tau).max(norm_atz / tau),
        qx,
        bz,
        norm_atz,
        norm_ax_s,
        norm_x,
        norm_z,
        norm_px,
    }
}

/// The Newton direction for complementarity right-hand side `d_s` (in `vec.d_s`), `d_κ`, and
/// residual weight `weight` (1 − σ): fills `dx`, `dz`, `ds`, returns `(Δτ, Δκ)`.
#[allow(clippy::too_many_arguments)]
fn direction<T: RealField + Copy, K: KktSystem<T>>(
    p: &[T],
    con: &Constraints<'_, T>,
    vec: &mut Vectors<'_, T>,
    kkt: &mut K,
    settings: &Settings<T>,
    st: &State<T>,
    r_tau: T,
    d_kappa: T,
    weight: T,
    tau_den: T,
) -> (T, T) {
    let d = con.dims;
    let (ne, m) = (d.n_eq, d.m());
    let scaling = Scaling {
        w: &*vec.w,
        eta: &*vec.eta,
    };
    // rhs_z = −w r_z + W (λ \ d_s) on cone rows, −w r_z on equality rows.
    jordan_div(con, vec.lambda, vec.d_s, vec.tmp_a);
    w_mul(con, &scaling, vec.tmp_a, vec.tmp_b, false);
    for i in 0..m {
        vec.rhs_z[i] = -weight * vec.rz[i] + if i >= ne { vec.tmp_b[i] } else { T::zero() };
    }
    for i in 0..d.n {
        vec.rhs_x[i] = -weight * vec.rx[i];
    }
    kkt.solve(
        p, con, &scaling, settings, vec.rhs_x, vec.rhs_z, vec.x2, vec.z2,
    );
    // Δτ = (w r_τ − d_κ/τ + (q + 2Px/τ)ᵀx2 + b_cᵀz2) / (‖x1 − x/τ‖²_P + ‖W z1‖² + κ/τ).
    let tau = st.tau;
    let two = c::<T>(2.0);
    let num = weight * r_tau - d_kappa / tau
        + dot(con.q, vec.x2)
        + two * dot(vec.px, vec.x2) / tau
        + dot(vec.bc, vec.z2);
    let d_tau = num / tau_den;
    for i in 0..d.n {
        vec.dx[i] = vec.x2[i] + d_tau * vec.x1[i];
    }
    for i in 0..m {
        vec.dz[i] = vec.z2[i] + d_tau * vec.z1[i];
    }
    // Δs from the linearised primal equation A_c Δx + Δs − b_c Δτ = −w r_z (equal to
    // −W(λ \ d_s) − W² Δz in exact arithmetic, but this keeps primal feasibility exact when the
    // cone rows of the KKT solve are ill-conditioned near the boundary); 0 on equality rows.
    con.mul_cone_rows(vec.dx, vec.ds);
    for i in 0..m {
        vec.ds[i] = if i >= ne {
            -weight * vec.rz[i] - vec.ds[i] + vec.bc[i] * d_tau
        } else {
            T::zero()
        };
    }
    let d_kappa_step = -(d_kappa + st.kappa * d_tau) / tau;
    (d_tau, d_kappa_step)
}

/// Largest step in (0, 1] keeping `s, z, τ, κ` in their cones.
fn step_limit<T: RealField + Copy>(
    con: &Constraints<'_, T>,
    vec: &Vectors<'_, T>,
    st: &State<T>,
    d_tau: T,
    d_kappa: T,
) -> T {
    let mut alpha = max_step(con, vec.s, vec.ds, T::one());
    alpha = max_step(con, vec.z, vec.dz, alpha);
    if d_tau < T::zero() {
        alpha = alpha.min(-st.tau / d_tau);
    }
    if d_kappa < T::zero() {
        alpha = alpha.min(-st.kappa / d_kappa);
    }
    alpha
}

fn infinity<T: RealField + Copy>() -> T {
    T::one() / T::zero()
}

fn finish<T: RealField + Copy>(
    status: Status,
    iterations: usize,
    mm: &Measures<T>,
    replaced: usize,
    px_norm: T,
) -> Info<T> {
    let _ = px_norm;
    let objective = match status {
        Status::PrimalInfeasible => infinity(),
        Status::DualInfeasible => -infinity::<T>(),
        _ => mm.pobj,
    };
    Info {
        status,
        iterations,
        objective,
        dual_objective: mm.dobj,
        primal_residual: mm.pres,
        dual_residual: mm.dres,
        gap: (mm.pobj - mm.dobj).abs(),
        mu: mm.mu,
        regularized_pivots: replaced,
        polished: false,
        active_set: false,
    }
}

fn iterate<T: RealField + Copy, K: KktSystem<T>>(
    p: &mut [T],
    con: &Constraints<'_, T>,
    vec: &mut Vectors<'_, T>,
    kkt: &mut K,
    settings: &Settings<T>,
    start: Start,
) -> Info<T> {
    let d = con.dims;
    let (n, ne, m) = (d.n, d.n_eq, d.m());
    let one = T::one();
    let nu = con.degree();
    con.conic_rhs(vec.bc);
    let mut replaced = 0;
    let mut st = State {
        tau: one,
        kappa: one,
        norm_bc: norm_inf(vec.bc),
        norm_q: norm_inf(con.q),
        norm_p: norm_inf(p),
    };

    // ---- Starting point.
    match start {
        Start::Cold => {
            // W = I: solve [P, A_cᵀ; A_c, −I_c] [x; z] = [−q; b_c]; then s = −z on cone rows.
            set_identity_scaling(con, vec.w, vec.eta);
            let ok = {
                let scaling = Scaling {
                    w: &*vec.w,
                    eta: &*vec.eta,
                };
                kkt.factor(p, con, &scaling, settings)
            };
            let Some(r) = ok else {
                let mm = measure(p, con, vec, &st, nu);
                return finish(Status::NumericalError, 0, &mm, replaced, T::zero());
            };
            replaced += r;
            for i in 0..n {
                vec.rhs_x[i] = -con.q[i];
            }
            copy(vec.bc, vec.rhs_z);
            {
                let scaling = Scaling {
                    w: &*vec.w,
                    eta: &*vec.eta,
                };
                kkt.solve(
                    p, con, &scaling, settings, vec.rhs_x, vec.rhs_z, vec.x, vec.z,
                );
            }
            for i in 0..m {
                vec.s[i] = if i >= ne { -vec.z[i] } else { T::zero() };
            }
            shift_into_interior(con, vec.s, one);
            shift_into_interior(con, vec.z, one);
        }
        Start::WarmPrimal | Start::WarmPrimalDual => {
            con.mul(vec.x, vec.tmp_a);
            for i in 0..m {
                vec.s[i] = if i >= ne {
                    vec.bc[i] - vec.tmp_a[i]
                } else {
                    T::zero()
                };
            }
            if start == Start::WarmPrimal {
                fill(&mut vec.z[ne..], T::zero());
                for (k, row) in (d.ineq_start()..d.soc_start()).enumerate() {
                    vec.z[row] = if con.nonneg_active(k) { one } else { T::zero() };
                }
                for i in 0..d.n_quad {
                    vec.z[d.soc_start() + i * d.soc_dim()] = one;
                }
            }
            let floor = c::<T>(1e-2);
            shift_into_interior(con, vec.s, floor);
            shift_into_interior(con, vec.z, floor);
        }
    }

    let mut small_steps = 0;
    let mut iter = 0;
    // The last step (α, Δτ, Δκ) and whether the point before it met `reduced_tol`, with its
    // residual quality: a step that makes a good point much worse (a breakdown of the last
    // digits, mostly in f32) is taken back.
    let mut last_step: Option<(T, T, T, T)> = None;
    loop {
        let mut mm = measure(p, con, vec, &st, nu);
        let quality = residual_quality(&mm);
        if let Some((alpha, dt, dk, previous)) = last_step {
            // Residuals that stay within the tolerances are f32 noise, not a breakdown.
            let floor = settings.tol_primal_rel.min(settings.tol_dual_rel);
            let blew_up = !(quality <= c::<T>(10.0) * previous.max(floor));
            if blew_up {
                for i in 0..n {
                    vec.x[i] -= alpha * vec.dx[i];
                }
                for i in 0..m {
                    vec.z[i] -= alpha * vec.dz[i];
                    vec.s[i] -= alpha * vec.ds[i];
                }
                st.tau -= alpha * dt;
                st.kappa -= alpha * dk;
                iter -= 1;
                mm = measure(p, con, vec, &st, nu);
                let px_norm = mm.norm_px;
                if converged(&mm, settings, None) {
                    unscale_all(vec, &st);
                    return finish(Status::Solved, iter, &mm, replaced, px_norm);
                }
                return stop_early(
                    vec,
                    &st,
                    &mm,
                    settings,
                    px_norm,
                    iter,
                    replaced,
                    Status::NumericalError,
                );
            }
        }
        let px_norm = mm.norm_px;
        let finite =
            mm.r_tau.is_finite() && mm.mu.is_finite() && mm.pres.is_finite() && mm.dres.is_finite();
        if !finite {
            return finish(Status::NumericalError, iter, &mm, replaced, px_norm);
        }
        if converged(&mm, settings, None) {
            unscale_all(vec, &st);
            return finish(Status::Solved, iter, &mm, replaced, px_norm);
        }
        if primal_infeasible(&mm, settings, None) {
            normalise_certificate(vec.z, -mm.bz);
            return finish(Status::PrimalInfeasible, iter, &mm, replaced, px_norm);
        }
        if dual_infeasible(&mm, settings, px_norm, st.norm_p, None) {
            normalise_certificate(vec.x, -mm.qx);
            return finish(Status::DualInfeasible, iter, &mm, replaced, px_norm);
        }
        let stop_early = |vec: &mut Vectors<'_, T>, fallback: Status, replaced: usize| {
            stop_early(vec, &st, &mm, settings, px_norm, iter, replaced, fallback)
        };
        if iter >= settings.max_iter {
            return stop_early(vec, Status::MaxIterations, replaced);
        }
        if small_steps >= 3 {
            return stop_early(vec, Status::NumericalError, replaced);
        }

        // ---- Scaling and factorisation.
        if !compute_scaling(con, vec.s, vec.z, vec.w, vec.eta, vec.lambda) {
            return stop_early(vec, Status::NumericalError, replaced);
        }
        let factored = {
            let scaling = Scaling {
                w: &*vec.w,
                eta: &*vec.eta,
            };
            kkt.factor(p, con, &scaling, settings)
        };
        let Some(r) = factored else {
            return stop_early(vec, Status::NumericalError, replaced);
        };
        replaced += r;
        let p_read: &[T] = p;

        // ---- The τ direction: K [x1; z1] = [−q; b_c], and the Δτ denominator.
        for i in 0..n {
            vec.rhs_x[i] = -con.q[i];
        }
        copy(vec.bc, vec.rhs_z);
        {
            let scaling = Scaling {
                w: &*vec.w,
                eta: &*vec.eta,
            };
            kkt.solve(
                p_read, con, &scaling, settings, vec.rhs_x, vec.rhs_z, vec.x1, vec.z1,
            );
            for i in 0..n {
                vec.tmp_n[i] = vec.x1[i] - vec.x[i] / st.tau;
            }
            symv_upper(p_read, n, vec.tmp_n, vec.rhs_x);
            let quad = dot(vec.tmp_n, vec.rhs_x);
            fill(&mut vec.tmp_b[..ne], T::zero());
            w_mul(con, &scaling, vec.z1, vec.tmp_b, false);
            let wz = dot(&vec.tmp_b[ne..], &vec.tmp_b[ne..]);
            let tau_den = quad.max(T::zero()) + wz + st.kappa / st.tau;

            // ---- Predictor (affine) step.
            jordan_mul(con, vec.lambda, vec.lambda, vec.d_s);
            let tk = st.tau * st.kappa;
            // The affine direction only sets the centring σ and the second-order term, so
            // it gets `refine_steps_predictor` refinement steps.
            let predictor_settings = Settings {
                refine_steps: settings.refine_steps_predictor.min(settings.refine_steps),
                ..*settings
            };
            let (dt_a, dk_a) = direction(
                p_read,
                con,
                vec,
                kkt,
                &predictor_settings,
                &st,
                mm.r_tau,
                tk,
                one,
                tau_den,
            );
            let alpha_aff = step_limit(con, vec, &st, dt_a, dk_a);
            let sigma = {
                let t = one - alpha_aff;
                t * t * t
            };
            // ---- Corrector: d_s = λ∘λ + (W⁻¹Δs_a)∘(WΔz_a) − σµe.
            let scaling = Scaling {
                w: &*vec.w,
                eta: &*vec.eta,
            };
            w_mul(con, &scaling, vec.ds, vec.tmp_a, true);
            w_mul(con, &scaling, vec.dz, vec.tmp_b, false);
            jordan_mul(con, vec.tmp_a, vec.tmp_b, vec.rhs_z);
            jordan_mul(con, vec.lambda, vec.lambda, vec.d_s);
            for i in ne..m {
                vec.d_s[i] += vec.rhs_z[i];
            }
            sub_identity(con, vec.d_s, sigma * mm.mu);
            let d_kappa = tk + dt_a * dk_a - sigma * mm.mu;
            let (dt, dk) = direction(
                p_read,
                con,
                vec,
                kkt,
                settings,
                &st,
                mm.r_tau,
                d_kappa,
                one - sigma,
                tau_den,
            );
            // A non-finite direction (a breakdown in the last digits, mostly in f32) must not
            // reach the iterate: stop at the current point instead.
            let finite_direction = dt.is_finite()
                && dk.is_finite()
                && norm_inf(vec.dx).is_finite()
                && norm_inf(vec.dz).is_finite()
                && norm_inf(vec.ds).is_finite();
            if !finite_direction {
                return stop_early(vec, Status::NumericalError, replaced);
            }
            let alpha = (settings.step_fraction * step_limit(con, vec, &st, dt, dk)).min(one);
            super::trace!(
                "it {iter} mu {:?} tau {:?} kappa {:?} pres {:?} dres {:?} pobj {:?} dobj {:?} a_aff {:?} sigma {:?} alpha {:?}",
                mm.mu, st.tau, st.kappa, mm.pres, mm.dres, mm.pobj, mm.dobj, alpha_aff, sigma, alpha
            );
            if !(alpha > c::<T>(1e-10)) {
                small_steps += 1;
                if !(alpha > T::zero()) {
                    return stop_early(vec, Status::NumericalError, replaced);
                }
            } else {
                small_steps = 0;
            }
            // ---- Update.
            for i in 0..n {
                vec.x[i] += alpha * vec.dx[i];
            }
            for i in 0..m {
                vec.z[i] += alpha * vec.dz[i];
                vec.s[i] += alpha * vec.ds[i];
            }
            st.tau += alpha * dt;
            st.kappa += alpha * dk;
            last_step = if converged(&mm, settings, Some(settings.reduced_tol)) {
                Some((alpha, dt, dk, quality))
            } else {
                None
            };
        }
        iter += 1;
    }
}

/// Ends the iteration early: `AlmostSolved` or a loose certificate at `reduced_tol`, else `fallback`.
#[allow(clippy::too_many_arguments)]
fn stop_early<T: RealField + Copy>(
    vec: &mut Vectors<'_, T>,
    st: &State<T>,
    mm: &Measures<T>,
    settings: &Settings<T>,
    px_norm: T,
    iter: usize,
    replaced: usize,
    fallback: Status,
) -> Info<T> {
    let reduced = Some(settings.reduced_tol);
    let status = if converged(mm, settings, reduced) {
        unscale_all(vec, st);
        Status::AlmostSolved
    } else if primal_infeasible(mm, settings, reduced) {
        normalise_certificate(vec.z, -mm.bz);
        Status::PrimalInfeasible
    } else if dual_infeasible(mm, settings, px_norm, st.norm_p, reduced) {
        normalise_certificate(vec.x, -mm.qx);
        Status::DualInfeasible
    } else {
        // Leave the best primal–dual estimate (what the polish starts from).
        if st.tau > T::zero() && st.tau.is_finite() {
            unscale_all(vec, st);
        }
        fallback
    };
    finish(status, iter, mm, replaced, px_norm)
}

/// Scaled residual size used to notice a step that ruins a good point.
fn residual_quality<T: RealField + Copy>(mm: &Measures<T>) -> T {
    (mm.pres / (T::one() + mm.pres_scale)).max(mm.dres / (T::one() + mm.dres_scale))
}

fn set_identity_scaling<T: RealField + Copy>(con: &Constraints<'_, T>, w: &mut [T], eta: &mut [T]) {
    let d = con.dims;
    fill(w, T::zero());
    for (k, row) in (d.ineq_start()..d.soc_start()).enumerate() {
        if con.nonneg_active(k) {
            w[row] = T::one();
        }
    }
    for i in 0..d.n_quad {
        w[d.soc_start() + i * d.soc_dim()] = T::one();
    }
    fill(eta, T::one());
}

/// Turns the embedding's iterate into the solution `x/τ, z/τ, s/τ`.
fn unscale_all<T: RealField + Copy>(vec: &mut Vectors<'_, T>, st: &State<T>) {
    let inv = T::one() / st.tau;
    for v in vec
        .x
        .iter_mut()
        .chain(vec.z.iter_mut())
        .chain(vec.s.iter_mut())
    {
        *v *= inv;
    }
}

/// Scales a certificate so its defining inner product is −1.
fn normalise_certificate<T: RealField + Copy>(v: &mut [T], value: T) {
    if value > T::zero() {
        let inv = T::one() / value;
        for x in v.iter_mut() {
            *x *= inv;
        }
    }
}

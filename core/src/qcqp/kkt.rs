//! The Newton (KKT) system of the interior-point method and its dense solver.
//!
//! Every step solves
//!
//! ```text
//! [ P    A_cᵀ ] [dx]   [rx]
//! [ A_c  −H   ] [dz] = [rz]        H = blockdiag(0 on equality rows, W² on cone rows)
//! ```
//!
//! The algorithm only talks to [`KktSystem`], so a stage-structured (Riccati) solver can replace
//! [`DenseKkt`] without touching the iteration.
//!
//! [`DenseKkt`] eliminates what is cheap and well conditioned and keeps the rest as rows of a
//! quasi-definite system:
//! - bound rows are eliminated: `dz = W⁻²(±dx_j − rz)` puts `1/W²` on the diagonal;
//! - a quadratic cone `i` (rows `B_i = [q_iᵀ; −√2 L_iᵀ; −q_iᵀ]`) has
//!   `B_iᵀ W⁻² B_i = ρ_i (L_i L_iᵀ + u_i u_iᵀ)` with `ρ_i = 2/η_i²` and `u_i = B_iᵀ J w̄_i`
//!   (because `W⁻² = η⁻²(2 J w̄ w̄ᵀ J − J)` and `−B_iᵀ J B_i = 2 L_i L_iᵀ`). The rank-`rank`
//!   part goes into `K₀`; the rank-1 part grows like `1/µ` as the cone becomes active, so it stays
//!   out of the Cholesky factor as an extra row `û_iᵀ dx − t̂_i/ρ̂_i = …` (`û = u/‖u‖`,
//!   `ρ̂ = ρ‖u‖²`);
//! - equalities (`−εI`), general inequalities (`−W²`) and those cone rows form `C` (`k × n`).
//!
//! Then `K₀ = P + D + Σ ρ_i L_i L_iᵀ + εI = L Lᵀ` and `S = C K₀⁻¹ Cᵀ + E` (both in place by
//! Cholesky; `S` is positive definite). Iterative refinement against the unregularised system
//! removes the bias of `ε`.

use super::cones::Scaling;
use super::linalg::{
    axpy, backward_solve, cholesky_in_place, copy, dot, fill, forward_solve,
    forward_solve_transposed, norm_inf, symv_upper,
};
use super::problem::Constraints;
use super::settings::Settings;
use nalgebra::RealField;

/// A factorisation of the KKT matrix for the current scaling.
pub(crate) trait KktSystem<T: RealField + Copy> {
    /// Factors the KKT matrix. `p` is the problem's `P` buffer (upper triangle read; the solver
    /// may use the strict lower triangle). Returns the number of regularised pivots, or `None`
    /// if the factorisation broke down (non-finite values).
    fn factor(
        &mut self,
        p: &mut [T],
        con: &Constraints<'_, T>,
        scaling: &Scaling<'_, T>,
        settings: &Settings<T>,
    ) -> Option<usize>;

    /// Solves the system with right-hand side `(rx, rz)` into `(dx, dz)`.
    #[allow(clippy::too_many_arguments)]
    fn solve(
        &mut self,
        p: &[T],
        con: &Constraints<'_, T>,
        scaling: &Scaling<'_, T>,
        settings: &Settings<T>,
        rx: &[T],
        rz: &[T],
        dx: &mut [T],
        dz: &mut [T],
    );
}

/// m-vectors [`DenseKkt`] uses as scratch.
pub(crate) const KKT_M_VECTORS: usize = 4;

/// Dense KKT solver on borrowed workspace buffers (`k` = Schur rows).
pub(crate) struct DenseKkt<'a, T> {
    /// Diagonal of `K₀`, then of its Cholesky factor (`n`).
    pub kx_diag: &'a mut [T],
    /// Four n-vectors of scratch.
    pub scratch_n: &'a mut [T],
    /// Four m-vectors of scratch.
    pub scratch_m: &'a mut [T],
    /// `V = L⁻¹ Cᵀ` stored row-major as `n × k` (row `i` holds entry `i` of every `v_r`).
    pub v: &'a mut [T],
    /// Schur complement, strict lower triangle then factor (`k × k`).
    pub schur: &'a mut [T],
    /// Three k-vectors: Schur diagonal, then scratch.
    pub kvec: &'a mut [T],
    /// Normalised cone rows `û_i` (`n_quad × n`).
    pub u: &'a mut [T],
    /// Per cone: `ρ_i`, `ρ̂_i`, `‖u_i‖` (`3 × n_quad`).
    pub qvec: &'a mut [T],
}

/// One past the last nonzero entry of `v` (0 if all zero).
#[inline]
fn support_end<T: RealField + Copy>(v: &[T]) -> usize {
    v.iter().rposition(|x| *x != T::zero()).map_or(0, |i| i + 1)
}

/// `K += Σ_k c_k c_kᵀ` on the strict lower triangle (stride `n`) and the diagonal, for up to
/// four vectors `c_k` stored back to back in `c` (`count × n`), in one pass over `K`.
pub(crate) fn rank_update<T: RealField + Copy>(
    lower: &mut [T],
    diag: &mut [T],
    n: usize,
    c: &[T],
    count: usize,
) {
    // Rows past the last nonzero of every vector get nothing: skip them (the MPC's cone
    // factors are supported on a prefix of the variables, the stages up to the constraint's).
    let rows = (0..count)
        .map(|k| support_end(&c[k * n..(k + 1) * n]))
        .max()
        .unwrap_or(0);
    if count == 4 {
        let (c0, rest) = c.split_at(n);
        let (c1, rest) = rest.split_at(n);
        let (c2, c3) = rest.split_at(n);
        for i in 0..rows {
            let row = &mut lower[i * n..i * n + i];
            let (a0, a1, a2, a3) = (c0[i], c1[i], c2[i], c3[i]);
            for ((((r, x0), x1), x2), x3) in row.iter_mut().zip(c0).zip(c1).zip(c2).zip(c3) {
                *r += a0 * *x0 + a1 * *x1 + a2 * *x2 + a3 * *x3;
            }
            diag[i] += a0 * a0 + a1 * a1 + a2 * a2 + a3 * a3;
        }
    } else if count == 2 {
        let (c0, rest) = c.split_at(n);
        let c1 = &rest[..n];
        for i in 0..rows {
            let row = &mut lower[i * n..i * n + i];
            let (a0, a1) = (c0[i], c1[i]);
            for ((r, x0), x1) in row.iter_mut().zip(c0).zip(c1) {
                *r += a0 * *x0 + a1 * *x1;
            }
            diag[i] += a0 * a0 + a1 * a1;
        }
    } else {
        for k in 0..count {
            let ck = &c[k * n..(k + 1) * n];
            for i in 0..rows {
                axpy(ck[i], &ck[..i], &mut lower[i * n..i * n + i]);
                diag[i] += ck[i] * ck[i];
            }
        }
    }
}

pub(crate) fn sqrt2<T: RealField + Copy>() -> T {
    nalgebra::convert(core::f64::consts::SQRT_2)
}

/// Row `r` of `C` (`A`, then `G`, then `û`).
#[inline]
fn c_row<'a, T>(con: &Constraints<'a, T>, u: &'a [T], r: usize) -> &'a [T] {
    let d = con.dims;
    let n = d.n;
    if r < d.n_eq {
        &con.a[r * n..(r + 1) * n]
    } else if r < d.n_eq + d.n_ineq {
        let i = r - d.n_eq;
        &con.g[i * n..(i + 1) * n]
    } else {
        let i = r - d.n_eq - d.n_ineq;
        &u[i * n..(i + 1) * n]
    }
}

/// The unregularised `E` of row `r` (0 for equalities, `W²` for inequalities, `1/ρ̂` for cones).
#[inline]
fn e_true<T: RealField + Copy>(
    con: &Constraints<'_, T>,
    scaling: &Scaling<'_, T>,
    qvec: &[T],
    r: usize,
) -> T {
    let d = con.dims;
    if r < d.n_eq {
        T::zero()
    } else if r < d.n_eq + d.n_ineq {
        let w = scaling.w[d.ineq_start() + r - d.n_eq];
        w * w
    } else {
        T::one() / qvec[d.n_quad + r - d.n_eq - d.n_ineq]
    }
}

/// Forms `S = V Vᵀ + diag` (`V` is `n × k` row-major, `schur_diag` holds the diagonal term on
/// entry) and factors it in place (strict lower triangle of `schur`, `k × k`, and
/// `schur_diag`); returns the number of regularised pivots.
pub(crate) fn factor_schur<T: RealField + Copy>(
    v: &[T],
    n: usize,
    k: usize,
    schur: &mut [T],
    schur_diag: &mut [T],
    settings: &Settings<T>,
) -> usize {
    for r in 0..k {
        for c in 0..r {
            schur[r * k + c] = T::zero();
        }
    }
    // Σ_i (row i of V)(row i of V)ᵀ, four rows per pass over S.
    let mut i = 0;
    while i < n {
        let count = (n - i).min(4);
        rank_update(schur, schur_diag, k, &v[i * k..(i + count) * k], count);
        i += count;
    }
    cholesky_in_place(
        schur,
        schur_diag,
        k,
        settings.dynamic_reg_threshold,
        settings.dynamic_reg,
    )
}

/// Solves `[K₀, Cᵀ; C, −(E+ε)] [x; y] = [rx; ry]` with the factors (`v` = `L⁻¹Cᵀ`, `n × k`);
/// `x` holds `rx` on entry.
#[allow(clippy::too_many_arguments)]
pub(crate) fn factored_solve<T: RealField + Copy>(
    p_lower: &[T],
    kx_diag: &[T],
    v: &[T],
    schur: &[T],
    schur_diag: &[T],
    n: usize,
    k: usize,
    x: &mut [T],
    ry: &[T],
    y: &mut [T],
) {
    forward_solve(p_lower, kx_diag, n, x);
    for r in 0..k {
        y[r] = -ry[r];
    }
    for i in 0..n {
        axpy(x[i], &v[i * k..(i + 1) * k], &mut y[..k]);
    }
    forward_solve(schur, schur_diag, k, y);
    backward_solve(schur, schur_diag, k, y);
    for i in 0..n {
        x[i] -= dot(&v[i * k..(i + 1) * k], &y[..k]);
    }
    backward_solve(p_lower, kx_diag, n, x);
}

impl<T: RealField + Copy> KktSystem<T> for DenseKkt<'_, T> {
    fn factor(
        &mut self,
        p: &mut [T],
        con: &Constraints<'_, T>,
        scaling: &Scaling<'_, T>,
        settings: &Settings<T>,
    ) -> Option<usize> {
        let d = con.dims;
        let (n, k, nq) = (d.n, d.k(), d.n_quad);
        // K₀ starts as P: mirror the upper triangle into the strict lower one.
        let mut p_scale = T::one();
        for i in 0..n {
            self.kx_diag[i] = p[i * n + i];
            p_scale = p_scale.max(p[i * n + i].abs());
            for j in 0..i {
                p[i * n + j] = p[j * n + i];
            }
        }
        // Bounds: diagonal terms z/s = 1/W².
        for j in 0..n {
            self.kx_diag[j] += bound_diag(con, scaling, j);
        }
        // Cones: ρ_i L_i L_iᵀ into K₀ (up to four columns per pass), û_i and ρ̂_i for C.
        cone_directions(con, scaling, self.u, self.qvec);
        let mut filled = 0;
        let total = nq * d.rank;
        let mut done = 0;
        for i in 0..nq {
            let root = self.qvec[i].sqrt();
            for l in 0..d.rank {
                let c = &mut self.scratch_n[filled * n..(filled + 1) * n];
                for (ci, li) in c.iter_mut().zip(con.l_col(i, l)) {
                    *ci = root * *li;
                }
                filled += 1;
                done += 1;
                if filled == 4 || done == total {
                    rank_update(p, self.kx_diag, n, self.scratch_n, filled);
                    filled = 0;
                }
            }
        }
        // Static regularisation, then Cholesky with dynamic regularisation of tiny pivots.
        let reg = settings.static_reg * p_scale;
        for dj in self.kx_diag.iter_mut() {
            *dj += reg;
        }
        let mut replaced = cholesky_in_place(
            p,
            self.kx_diag,
            n,
            settings.dynamic_reg_threshold,
            settings.dynamic_reg,
        );
        if !self.kx_diag.iter().all(|v| v.is_finite()) {
            return None;
        }
        // S = V Vᵀ + E + ε with V = L⁻¹ Cᵀ, kept transposed (`vt`, n × k).
        for r in 0..k {
            let row = c_row(con, self.u, r);
            for i in 0..n {
                self.v[i * k + r] = row[i];
            }
        }
        forward_solve_transposed(p, self.kx_diag, n, k, &mut self.v[..k * n]);
        let schur_diag = &mut self.kvec[..k];
        for r in 0..k {
            // Only equality rows need the regularisation (redundant rows); the others have
            // E > 0, and regularising a tiny E = 1/ρ̂ of an active cone would swamp it.
            let e_reg = if r < d.n_eq { reg } else { T::zero() };
            schur_diag[r] = e_true(con, scaling, self.qvec, r) + e_reg;
        }
        replaced += factor_schur(self.v, n, k, self.schur, schur_diag, settings);
        if !schur_diag.iter().all(|v| v.is_finite()) {
            return None;
        }
        Some(replaced)
    }

    fn solve(
        &mut self,
        p: &[T],
        con: &Constraints<'_, T>,
        scaling: &Scaling<'_, T>,
        settings: &Settings<T>,
        rx: &[T],
        rz: &[T],
        dx: &mut [T],
        dz: &mut [T],
    ) {
        let scratch_m = core::mem::take(&mut self.scratch_m);
        let scratch_n = core::mem::take(&mut self.scratch_n);
        refined_solve(
            p,
            con,
            scaling,
            settings,
            Rhs { rx, rz },
            dx,
            dz,
            scratch_n,
            scratch_m,
            |rx, rz, dx, dz, scratch| self.solve_once(p, con, scaling, rx, rz, dx, dz, scratch),
        );
        self.scratch_m = scratch_m;
        self.scratch_n = scratch_n;
    }
}

/// `Σ 1/W²` over the bounds of variable `j` (the diagonal the bound rows add to `K₀`).
#[inline]
pub(crate) fn bound_diag<T: RealField + Copy>(
    con: &Constraints<'_, T>,
    scaling: &Scaling<'_, T>,
    j: usize,
) -> T {
    let d = con.dims;
    let mut sum = T::zero();
    for row in [d.upper_start() + j, d.lower_start() + j] {
        let w = scaling.w[row];
        if w > T::zero() {
            sum += T::one() / (w * w);
        }
    }
    sum
}

/// Per cone `i`: `ρ_i = 2/η_i²` (`qvec[i]`), the normalised row `û_i` (`u`, `n_quad × n`),
/// `ρ̂_i = ρ_i ‖u_i‖²` (`qvec[n_quad + i]`) and `‖u_i‖` (`qvec[2 n_quad + i]`).
pub(crate) fn cone_directions<T: RealField + Copy>(
    con: &Constraints<'_, T>,
    scaling: &Scaling<'_, T>,
    u_all: &mut [T],
    qvec: &mut [T],
) {
    let d = con.dims;
    let (n, nq, sd) = (d.n, d.n_quad, d.soc_dim());
    let two = T::one() + T::one();
    let s2 = sqrt2::<T>();
    for i in 0..nq {
        let row = d.soc_start() + i * sd;
        let w = &scaling.w[row..row + sd];
        let eta = scaling.eta[i];
        let rho = two / (eta * eta);
        qvec[i] = rho;
        // u = Bᵀ J w̄ = q_i (w̄₀ + w̄_last) + √2 Σ_l w̄_{1+l} L_l.
        let u = &mut u_all[i * n..(i + 1) * n];
        con.cone_scale(i, w[0] + w[sd - 1], con.q_quad(i), u);
        for l in 0..d.rank {
            con.cone_axpy(i, s2 * w[1 + l], con.l_col(i, l), u);
        }
        let norm = con.cone_dot(i, u, u).sqrt();
        if norm > T::zero() {
            for ui in u.iter_mut() {
                *ui /= norm;
            }
            qvec[nq + i] = rho * norm * norm;
        } else {
            qvec[nq + i] = rho;
        }
        qvec[2 * nq + i] = norm;
    }
}

/// The reduced right-hand side: bound and cone rows of `(rx, rz)` eliminated into `f` (`n`),
/// and `ry` (`k`: equality, inequality, then one per cone) for the rows kept.
pub(crate) fn reduce_rhs<T: RealField + Copy>(
    con: &Constraints<'_, T>,
    scaling: &Scaling<'_, T>,
    qvec: &[T],
    rx: &[T],
    rz: &[T],
    f: &mut [T],
    ry: &mut [T],
) {
    let d = con.dims;
    let (n, ne, nq, sd) = (d.n, d.n_eq, d.n_quad, d.soc_dim());
    let s2 = sqrt2::<T>();
    copy(rx, f);
    for j in 0..n {
        let (up, lo) = (d.upper_start() + j, d.lower_start() + j);
        let (wu, wl) = (scaling.w[up], scaling.w[lo]);
        if wu > T::zero() {
            f[j] += rz[up] / (wu * wu);
        }
        if wl > T::zero() {
            f[j] -= rz[lo] / (wl * wl);
        }
    }
    copy(&rz[..ne + d.n_ineq], &mut ry[..ne + d.n_ineq]);
    for i in 0..nq {
        let row = d.soc_start() + i * sd;
        let (w, r) = (&scaling.w[row..row + sd], &rz[row..row + sd]);
        let eta = scaling.eta[i];
        // −η⁻² Bᵀ J r = −η⁻² (q_i (r₀ + r_last) + √2 Σ r_{1+l} L_l).
        let inv_eta2 = T::one() / (eta * eta);
        con.cone_axpy(i, -inv_eta2 * (r[0] + r[sd - 1]), con.q_quad(i), f);
        for l in 0..d.rank {
            con.cone_axpy(i, -inv_eta2 * s2 * r[1 + l], con.l_col(i, l), f);
        }
        // Row û: ûᵀdx − t̂/ρ̂ = w̄ᵀ J r / ‖u‖.
        let wjr = w[0] * r[0] - dot(&w[1..], &r[1..]);
        let norm = qvec[2 * nq + i];
        ry[ne + d.n_ineq + i] = if norm > T::zero() {
            wjr / norm
        } else {
            T::zero()
        };
    }
}

/// Recovers `dz` from `dx` and the kept rows' unknowns `y` (`k`): equalities and inequalities
/// directly, bounds `dz = W⁻²(±dx − rz)`, cones `dz = J w̄ t − η⁻² J (B dx − rz)` with
/// `t = t̂/‖u‖`. `bdx` is an m-vector of scratch.
#[allow(clippy::too_many_arguments)]
pub(crate) fn recover_dz<T: RealField + Copy>(
    con: &Constraints<'_, T>,
    scaling: &Scaling<'_, T>,
    qvec: &[T],
    rz: &[T],
    dx: &[T],
    y: &[T],
    dz: &mut [T],
    bdx: &mut [T],
) {
    let d = con.dims;
    let (n, ne, m, nq, sd) = (d.n, d.n_eq, d.m(), d.n_quad, d.soc_dim());
    fill(&mut dz[..m], T::zero());
    copy(&y[..ne + d.n_ineq], &mut dz[..ne + d.n_ineq]);
    for j in 0..n {
        let (up, lo) = (d.upper_start() + j, d.lower_start() + j);
        let (wu, wl) = (scaling.w[up], scaling.w[lo]);
        if wu > T::zero() {
            dz[up] = (dx[j] - rz[up]) / (wu * wu);
        }
        if wl > T::zero() {
            dz[lo] = (-dx[j] - rz[lo]) / (wl * wl);
        }
    }
    con.mul_soc_rows(dx, bdx);
    for i in 0..nq {
        let row = d.soc_start() + i * sd;
        let w = &scaling.w[row..row + sd];
        let eta = scaling.eta[i];
        let inv_eta2 = T::one() / (eta * eta);
        let norm = qvec[2 * nq + i];
        let t = if norm > T::zero() {
            y[ne + d.n_ineq + i] / norm
        } else {
            T::zero()
        };
        let out = &mut dz[row..row + sd];
        out[0] = w[0] * t - inv_eta2 * (bdx[row] - rz[row]);
        for j in 1..sd {
            out[j] = -w[j] * t + inv_eta2 * (bdx[row + j] - rz[row + j]);
        }
    }
}

/// A right-hand side `(rx, rz)` of the KKT system.
#[derive(Clone, Copy)]
pub(crate) struct Rhs<'a, T> {
    pub rx: &'a [T],
    pub rz: &'a [T],
}

/// Solves with `once` (one solve with the factors) and refines against the exact
/// (unregularised, unreduced) system. `scratch_n` holds two n-vectors, `scratch_m` four m-vectors;
/// `once(rx, rz, dx, dz, scratch_m1)` gets one m-vector of scratch.
#[allow(clippy::too_many_arguments)]
pub(crate) fn refined_solve<T: RealField + Copy>(
    p: &[T],
    con: &Constraints<'_, T>,
    scaling: &Scaling<'_, T>,
    settings: &Settings<T>,
    rhs: Rhs<'_, T>,
    dx: &mut [T],
    dz: &mut [T],
    scratch_n: &mut [T],
    scratch_m: &mut [T],
    mut once: impl FnMut(&[T], &[T], &mut [T], &mut [T], &mut [T]),
) {
    let d = con.dims;
    let (n, m) = (d.n, d.m());
    let (rx, rz) = (rhs.rx, rhs.rz);
    let (err_z, rest) = scratch_m.split_at_mut(m);
    let (corr_z, rest) = rest.split_at_mut(m);
    let inner_m = &mut rest[m..2 * m];
    let (err_x, corr_x) = scratch_n.split_at_mut(n);
    let corr_x = &mut corr_x[..n];
    once(rx, rz, dx, dz, inner_m);
    let scale = T::one() + norm_inf(rx).max(norm_inf(rz));
    let target = settings.refine_tolerance * scale;
    let mut last_err: Option<T> = None;
    for _ in 0..settings.refine_steps {
        // err = (rx, rz) − [P, A_cᵀ; A_c, −H] (dx, dz).
        symv_upper(p, n, dx, err_x);
        con.mul_t_add(dz, err_x);
        for i in 0..n {
            err_x[i] = rx[i] - err_x[i];
        }
        // Second-order-cone rows hold by construction (`dz` comes from the W⁻² form in
        // `recover_dz`); their residual in the W² form is rounding noise of order ε‖W‖²‖dz‖,
        // which near the cone boundary in f32 exceeds the residual and made refinement
        // diverge. So they count as 0 and are not evaluated at all.
        con.mul_linear_rows(dx, err_z);
        for i in 0..d.soc_start() {
            // H dz = W(W dz) on nonnegative rows (same rounding as two `w_mul`s), 0 on
            // equality rows and absent bounds.
            let w = scaling.w[i];
            let h_dz = if i >= d.n_eq && w > T::zero() {
                dz[i] * w * w
            } else {
                T::zero()
            };
            err_z[i] = rz[i] - err_z[i] + h_dz;
        }
        fill(&mut err_z[d.soc_start()..m], T::zero());
        let err = norm_inf(err_x).max(norm_inf(err_z));
        super::trace!("   refine err {:?} target {:?}", err, target);
        if let Some(previous) = last_err {
            if !(err < previous) {
                // The last correction did not help: undo it and stop.
                for i in 0..n {
                    dx[i] -= corr_x[i];
                }
                for i in 0..m {
                    dz[i] -= corr_z[i];
                }
                break;
            }
        }
        if err <= target {
            break;
        }
        last_err = Some(err);
        once(err_x, err_z, corr_x, corr_z, inner_m);
        for i in 0..n {
            dx[i] += corr_x[i];
        }
        for i in 0..m {
            dz[i] += corr_z[i];
        }
    }
}

impl<T: RealField + Copy> DenseKkt<'_, T> {
    /// One solve with the factors (no refinement): reduce, solve, recover `dz`.
    /// `scratch_m` is one m-vector.
    #[allow(clippy::too_many_arguments)]
    fn solve_once(
        &mut self,
        p: &[T],
        con: &Constraints<'_, T>,
        scaling: &Scaling<'_, T>,
        rx: &[T],
        rz: &[T],
        dx: &mut [T],
        dz: &mut [T],
        scratch_m: &mut [T],
    ) {
        let d = con.dims;
        let (n, k) = (d.n, d.k());
        let (kx_diag, v, schur, qvec) = (&*self.kx_diag, &*self.v, &*self.schur, &*self.qvec);
        let (schur_diag, rest) = self.kvec.split_at_mut(k);
        let (ry, rest) = rest.split_at_mut(k);
        let y = &mut rest[..k];
        reduce_rhs(con, scaling, qvec, rx, rz, dx, ry);
        factored_solve(p, kx_diag, v, schur, schur_diag, n, k, dx, ry, y);
        recover_dz(con, scaling, qvec, rz, dx, y, dz, scratch_m);
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::qcqp::cones::{compute_scaling, w_mul};
    use crate::qcqp::dims::Dims;
    use crate::qcqp::problem::{Support, MAX_SUPPORTS};

    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        }
    }

    /// The buffers a [`DenseKkt`] borrows, sized for `dims`.
    struct KktBuffers {
        kx_diag: std::vec::Vec<f64>,
        scratch_n: std::vec::Vec<f64>,
        scratch_m: std::vec::Vec<f64>,
        v: std::vec::Vec<f64>,
        schur: std::vec::Vec<f64>,
        kvec: std::vec::Vec<f64>,
        u: std::vec::Vec<f64>,
        qvec: std::vec::Vec<f64>,
    }

    impl KktBuffers {
        fn new(dims: Dims) -> Self {
            let (n, m, k) = (dims.n, dims.m(), dims.k());
            Self {
                kx_diag: std::vec![0.0; n],
                scratch_n: std::vec![0.0; 4 * n],
                scratch_m: std::vec![0.0; KKT_M_VECTORS * m],
                v: std::vec![0.0; k * n],
                schur: std::vec![0.0; k * k],
                kvec: std::vec![0.0; 3 * k],
                u: std::vec![0.0; dims.n_quad * n],
                qvec: std::vec![0.0; 3 * dims.n_quad],
            }
        }

        fn kkt(&mut self) -> DenseKkt<'_, f64> {
            DenseKkt {
                kx_diag: &mut self.kx_diag,
                scratch_n: &mut self.scratch_n,
                scratch_m: &mut self.scratch_m,
                v: &mut self.v,
                schur: &mut self.schur,
                kvec: &mut self.kvec,
                u: &mut self.u,
                qvec: &mut self.qvec,
            }
        }
    }

    /// Residual of one KKT solve against the exact system, for random interior scalings.
    fn kkt_residual(dims: Dims, seed: u64, spread: f64) -> f64 {
        let mut rng = Lcg(seed);
        let (n, m) = (dims.n, dims.m());
        fn vals(rng: &mut Lcg, len: usize) -> std::vec::Vec<f64> {
            (0..len).map(|_| rng.next()).collect()
        }
        let mut p = vals(&mut rng, n * n);
        // P = MᵀM-ish symmetric PSD.
        let pm = p.clone();
        for i in 0..n {
            for j in 0..n {
                p[i * n + j] =
                    (0..n).map(|r| pm[r * n + i] * pm[r * n + j]).sum::<f64>() / n as f64;
            }
        }
        let q = vals(&mut rng, n);
        let a = vals(&mut rng, dims.n_eq * n);
        let b = vals(&mut rng, dims.n_eq);
        let g = vals(&mut rng, dims.n_ineq * n);
        let h = vals(&mut rng, dims.n_ineq);
        let lower = std::vec![-1.0; n];
        let upper = std::vec![1.0; n];
        let quad_l = vals(&mut rng, dims.n_quad * dims.rank * n);
        let quad_q = vals(&mut rng, dims.n_quad * n);
        let quad_r = vals(&mut rng, dims.n_quad);
        let con = Constraints {
            dims,
            q: &q,
            a: &a,
            b: &b,
            g: &g,
            h: &h,
            lower: &lower,
            upper: &upper,
            quad_l: &quad_l,
            quad_q: &quad_q,
            quad_r: &quad_r,
            supports: [Support::DENSE; MAX_SUPPORTS],
        }
        .with_supports();
        // Interior s, z with entries spread over many orders of magnitude.
        let mut s = std::vec![0.0; m];
        let mut z = std::vec![0.0; m];
        for i in dims.ineq_start()..m {
            s[i] = rng.next() * 0.1;
            z[i] = rng.next() * 0.1;
        }
        for i in dims.ineq_start()..dims.soc_start() {
            let e = spread * rng.next();
            s[i] = 10f64.powf(e);
            z[i] = 10f64.powf(-e);
        }
        for c in 0..dims.n_quad {
            let row = dims.soc_start() + c * dims.soc_dim();
            if spread > 0.0 {
                // Nearly complementary pair: z's tail points against s's tail.
                let scale = 10f64.powf(-spread * rng.next().abs());
                for j in row + 1..row + dims.soc_dim() {
                    z[j] = -scale * s[j];
                }
            }
            let ns: f64 = s[row + 1..row + dims.soc_dim()]
                .iter()
                .map(|v| v * v)
                .sum::<f64>()
                .sqrt();
            let nz: f64 = z[row + 1..row + dims.soc_dim()]
                .iter()
                .map(|v| v * v)
                .sum::<f64>()
                .sqrt();
            s[row] = ns * (1.0 + 10f64.powf(-spread * rng.next().abs()));
            z[row] = nz * (1.0 + 10f64.powf(-spread * rng.next().abs()));
        }
        let mut w = std::vec![0.0; m];
        let mut eta = std::vec![0.0; dims.n_quad];
        let mut lambda = std::vec![0.0; m];
        assert!(compute_scaling(&con, &s, &z, &mut w, &mut eta, &mut lambda));
        let scaling = Scaling { w: &w, eta: &eta };
        let mut buffers = KktBuffers::new(dims);
        let mut kkt = buffers.kkt();
        let settings = Settings::<f64>::default().with_refine_steps(0);
        kkt.factor(&mut p, &con, &scaling, &settings).unwrap();
        let rx = vals(&mut rng, n);
        let mut rz = vals(&mut rng, m);
        for i in dims.upper_start()..dims.soc_start() {
            if !con.nonneg_active(i - dims.ineq_start()) {
                rz[i] = 0.0;
            }
        }
        let (mut dx, mut dz) = (std::vec![0.0; n], std::vec![0.0; m]);
        kkt.solve(&p, &con, &scaling, &settings, &rx, &rz, &mut dx, &mut dz);
        // Exact residual.
        let mut ex = std::vec![0.0; n];
        symv_upper(&p, n, &dx, &mut ex);
        con.mul_t_add(&dz, &mut ex);
        let mut ez = std::vec![0.0; m];
        con.mul(&dx, &mut ez);
        let (mut t1, mut t2) = (std::vec![0.0; m], std::vec![0.0; m]);
        w_mul(&con, &scaling, &dz, &mut t1, false);
        w_mul(&con, &scaling, &t1, &mut t2, false);
        let mut worst: f64 = 0.0;
        for i in 0..n {
            worst = worst.max((ex[i] - rx[i]).abs());
        }
        for i in 0..m {
            let h = if i >= dims.n_eq { t2[i] } else { 0.0 };
            worst = worst.max((ez[i] - h - rz[i]).abs());
        }
        worst
    }

    #[test]
    fn dense_kkt_solves_the_exact_system() {
        let cases = [
            Dims {
                n: 6,
                n_eq: 0,
                n_ineq: 0,
                n_quad: 0,
                rank: 0,
            },
            Dims {
                n: 6,
                n_eq: 2,
                n_ineq: 0,
                n_quad: 0,
                rank: 0,
            },
            Dims {
                n: 6,
                n_eq: 0,
                n_ineq: 3,
                n_quad: 0,
                rank: 0,
            },
            Dims {
                n: 6,
                n_eq: 0,
                n_ineq: 0,
                n_quad: 1,
                rank: 2,
            },
            Dims {
                n: 6,
                n_eq: 2,
                n_ineq: 2,
                n_quad: 2,
                rank: 2,
            },
        ];
        for dims in cases {
            for spread in [0.0, 2.0, 5.0] {
                let r = kkt_residual(dims, 7, spread);
                std::println!("{dims:?} spread {spread}: residual {r:e}");
                assert!(r < 1e-6, "{dims:?} spread {spread}: residual {r:e}");
            }
        }
    }

    /// The regularised pivots of `K₀ = P + …` and of the Schur complement `S` for a problem
    /// with `n = 2`, equality rows `a` and no bounds (every bound row absent).
    fn regularised_pivots(p: [f64; 4], a: &[f64]) -> Option<usize> {
        let dims = Dims {
            n: 2,
            n_eq: a.len() / 2,
            n_ineq: 0,
            n_quad: 0,
            rank: 0,
        };
        let m = dims.m();
        let b = std::vec![0.0; dims.n_eq];
        let (lower, upper) = ([f64::NEG_INFINITY; 2], [f64::INFINITY; 2]);
        let con = Constraints {
            dims,
            q: &[0.0; 2],
            a,
            b: &b,
            g: &[],
            h: &[],
            lower: &lower,
            upper: &upper,
            quad_l: &[],
            quad_q: &[],
            quad_r: &[],
            supports: [Support::DENSE; MAX_SUPPORTS],
        }
        .with_supports();
        let (s, z) = (std::vec![1.0; m], std::vec![1.0; m]);
        let (mut w, mut lambda) = (std::vec![0.0; m], std::vec![0.0; m]);
        assert!(compute_scaling(&con, &s, &z, &mut w, &mut [], &mut lambda));
        let scaling = Scaling { w: &w, eta: &[] };
        let mut buffers = KktBuffers::new(dims);
        let mut kkt = buffers.kkt();
        // No static regularisation: in f64 it alone keeps a singular `P`'s pivot above the
        // dynamic threshold.
        let settings = Settings::default().with_static_reg(0.0);
        let mut p = p;
        kkt.factor(&mut p, &con, &scaling, &settings)
    }

    /// `factor` reports the pivots it regularised in both factorisations together: a
    /// singular `P` (its second pivot cancels) counts one in `K₀`, a repeated equality row one
    /// in `S`, both together two, and a well-posed system none.
    #[test]
    fn factor_counts_the_regularised_pivots_of_both_factors() {
        let (identity, singular) = ([1.0, 0.0, 0.0, 1.0], [1.0, 1.0, 1.0, 1.0]);
        let (single, repeated) = ([1.0, 2.0].as_slice(), [1.0, 2.0, 1.0, 2.0].as_slice());
        assert_eq!(regularised_pivots(identity, single), Some(0));
        assert_eq!(regularised_pivots(singular, &[]), Some(1));
        assert_eq!(regularised_pivots(identity, repeated), Some(1));
        assert_eq!(regularised_pivots(singular, repeated), Some(2));
    }
}

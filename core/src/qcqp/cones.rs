//! The cones of the conic form and their Nesterov–Todd scaling.
//!
//! Rows `[ineq_start, soc_start)` are nonnegative-cone rows (general inequalities, then upper and
//! lower bounds; rows of absent bounds are kept at `s = z = 0` and skipped), then one second-order
//! cone `{(t, u) : t ≥ ‖u‖}` of dimension `rank + 2` per quadratic constraint.
//!
//! For the nonnegative cone `W = diag(√(s/z))`, `λ = √(s z)`. For a second-order cone, with
//! `J = diag(1, −1, …)`, `s̄ = s/√(sᵀJs)`, `z̄ = z/√(zᵀJz)`, `γ = √((1 + s̄ᵀz̄)/2)`,
//! `w̄ = (s̄ + J z̄)/(2γ)` and `η = (sᵀJs / zᵀJz)^{1/4}`, the NT scaling is
//! `W = η [[w̄₀, w̄₁ᵀ], [w̄₁, I + w̄₁w̄₁ᵀ/(1 + w̄₀)]]`, symmetric, with `W z = W⁻¹ s = λ`.

use super::linalg::dot;
use super::problem::Constraints;
use nalgebra::RealField;

/// Scaling state: `w` holds `√(s/z)` on nonnegative rows and `w̄` on cone rows; `eta` one per cone.
pub(crate) struct Scaling<'a, T> {
    pub w: &'a [T],
    pub eta: &'a [T],
}

/// `(v₀ − ‖v₁‖)(v₀ + ‖v₁‖)`, i.e. `vᵀJv` computed without cancellation.
#[inline]
fn soc_residual<T: RealField + Copy>(v: &[T]) -> T {
    let tail = dot(&v[1..], &v[1..]).sqrt();
    (v[0] - tail) * (v[0] + tail)
}

/// Iterates over the cone blocks: `(first row, dimension, cone index)`.
#[inline]
fn soc_blocks(con: &Constraints<'_, impl Copy>) -> impl Iterator<Item = (usize, usize, usize)> {
    let d = con.dims;
    let sd = d.soc_dim();
    (0..d.n_quad).map(move |i| (d.soc_start() + i * sd, sd, i))
}

/// `Σ s_i z_i` over cone rows (the complementarity sum).
pub(crate) fn complementarity<T: RealField + Copy>(
    con: &Constraints<'_, T>,
    s: &[T],
    z: &[T],
) -> T {
    let d = con.dims;
    dot(&s[d.ineq_start()..d.m()], &z[d.ineq_start()..d.m()])
}

/// The smallest "distance" to the boundary: `min v_i` on active nonnegative rows, `v₀ − ‖v₁‖` on
/// cones (`+∞` proxy `max_value` if there are no cone rows).
pub(crate) fn margin<T: RealField + Copy>(con: &Constraints<'_, T>, v: &[T]) -> Option<T> {
    let d = con.dims;
    let mut best: Option<T> = None;
    let mut take = |x: T| {
        best = Some(match best {
            Some(b) if b <= x => b,
            _ => x,
        });
    };
    for k in 0..d.soc_start() - d.ineq_start() {
        if con.nonneg_active(k) {
            take(v[d.ineq_start() + k]);
        }
    }
    for (row, sd, _) in soc_blocks(con) {
        let cone = &v[row..row + sd];
        take(cone[0] - dot(&cone[1..], &cone[1..]).sqrt());
    }
    best
}

/// Moves `v` into the interior: adds `(floor − margin) e` if the margin is below `floor`
/// (`e` = ones on nonnegative rows, `(1, 0, …)` on cones). Absent bound rows are set to 0.
pub(crate) fn shift_into_interior<T: RealField + Copy>(
    con: &Constraints<'_, T>,
    v: &mut [T],
    floor: T,
) {
    let d = con.dims;
    let shift = match margin(con, v) {
        Some(m) if m < floor => floor - m,
        _ => T::zero(),
    };
    for k in 0..d.soc_start() - d.ineq_start() {
        let row = d.ineq_start() + k;
        v[row] = if con.nonneg_active(k) {
            v[row] + shift
        } else {
            T::zero()
        };
    }
    for (row, _, _) in soc_blocks(con) {
        v[row] += shift;
    }
}

/// Computes the NT scaling and `λ = W z`. Returns `false` if `s` or `z` is not interior.
pub(crate) fn compute_scaling<T: RealField + Copy>(
    con: &Constraints<'_, T>,
    s: &[T],
    z: &[T],
    w_out: &mut [T],
    eta_out: &mut [T],
    lambda: &mut [T],
) -> bool {
    let d = con.dims;
    let two = T::one() + T::one();
    for k in 0..d.soc_start() - d.ineq_start() {
        let row = d.ineq_start() + k;
        if con.nonneg_active(k) {
            let (sk, zk) = (s[row], z[row]);
            if !(sk > T::zero() && zk > T::zero()) {
                return false;
            }
            w_out[row] = (sk / zk).sqrt();
            lambda[row] = (sk * zk).sqrt();
        } else {
            w_out[row] = T::zero();
            lambda[row] = T::zero();
        }
    }
    for (row, sd, i) in soc_blocks(con) {
        let (sc, zc) = (&s[row..row + sd], &z[row..row + sd]);
        let (s_res, z_res) = (soc_residual(sc), soc_residual(zc));
        if !(s_res > T::zero() && z_res > T::zero() && sc[0] > T::zero() && zc[0] > T::zero()) {
            return false;
        }
        let (s_norm, z_norm) = (s_res.sqrt(), z_res.sqrt());
        // s̄ᵀz̄, then w̄ = (s̄ + J z̄) / (2γ).
        let sz = dot(sc, zc) / (s_norm * z_norm);
        let gamma = ((T::one() + sz) / two).sqrt();
        let w = &mut w_out[row..row + sd];
        w[0] = (sc[0] / s_norm + zc[0] / z_norm) / (two * gamma);
        for j in 1..sd {
            w[j] = (sc[j] / s_norm - zc[j] / z_norm) / (two * gamma);
        }
        eta_out[i] = (s_norm / z_norm).sqrt();
        soc_w_mul(w, eta_out[i], zc, &mut lambda[row..row + sd], false);
    }
    true
}

/// `out = W v` (or `W⁻¹ v` if `inverse`) on one cone block.
#[inline]
fn soc_w_mul<T: RealField + Copy>(w: &[T], eta: T, v: &[T], out: &mut [T], inverse: bool) {
    let tail_dot = dot(&w[1..], &v[1..]);
    let (sign, scale) = if inverse {
        (-T::one(), T::one() / eta)
    } else {
        (T::one(), eta)
    };
    let head = w[0] * v[0] + sign * tail_dot;
    let coef = sign * v[0] + tail_dot / (T::one() + w[0]);
    out[0] = scale * head;
    for j in 1..w.len() {
        out[j] = scale * (v[j] + coef * w[j]);
    }
}

/// `out = W v` (`inverse = false`) or `W⁻¹ v` on all cone rows.
pub(crate) fn w_mul<T: RealField + Copy>(
    con: &Constraints<'_, T>,
    scaling: &Scaling<'_, T>,
    v: &[T],
    out: &mut [T],
    inverse: bool,
) {
    let d = con.dims;
    for row in d.ineq_start()..d.soc_start() {
        let w = scaling.w[row];
        out[row] = if w > T::zero() {
            if inverse {
                v[row] / w
            } else {
                v[row] * w
            }
        } else {
            T::zero()
        };
    }
    for (row, sd, i) in soc_blocks(con) {
        soc_w_mul(
            &scaling.w[row..row + sd],
            scaling.eta[i],
            &v[row..row + sd],
            &mut out[row..row + sd],
            inverse,
        );
    }
}

/// Jordan product `out = u ∘ v` on cone rows.
pub(crate) fn jordan_mul<T: RealField + Copy>(
    con: &Constraints<'_, T>,
    u: &[T],
    v: &[T],
    out: &mut [T],
) {
    let d = con.dims;
    for row in d.ineq_start()..d.soc_start() {
        out[row] = u[row] * v[row];
    }
    for (row, sd, _) in soc_blocks(con) {
        let (uc, vc) = (&u[row..row + sd], &v[row..row + sd]);
        out[row] = dot(uc, vc);
        for j in 1..sd {
            out[row + j] = uc[0] * vc[j] + vc[0] * uc[j];
        }
    }
}

/// Solves `λ ∘ out = v` on cone rows (0 on absent bound rows).
pub(crate) fn jordan_div<T: RealField + Copy>(
    con: &Constraints<'_, T>,
    lambda: &[T],
    v: &[T],
    out: &mut [T],
) {
    let d = con.dims;
    for row in d.ineq_start()..d.soc_start() {
        let l = lambda[row];
        out[row] = if l > T::zero() { v[row] / l } else { T::zero() };
    }
    for (row, sd, _) in soc_blocks(con) {
        let (lc, vc) = (&lambda[row..row + sd], &v[row..row + sd]);
        let rho = soc_residual(lc);
        let y0 = (lc[0] * vc[0] - dot(&lc[1..], &vc[1..])) / rho;
        out[row] = y0;
        for j in 1..sd {
            out[row + j] = (vc[j] - y0 * lc[j]) / lc[0];
        }
    }
}

/// `v −= value · e` on cone rows (`e` = 1 on active nonnegative rows, `(1, 0, …)` on cones).
pub(crate) fn sub_identity<T: RealField + Copy>(con: &Constraints<'_, T>, v: &mut [T], value: T) {
    let d = con.dims;
    for k in 0..d.soc_start() - d.ineq_start() {
        if con.nonneg_active(k) {
            v[d.ineq_start() + k] -= value;
        }
    }
    for (row, _, _) in soc_blocks(con) {
        v[row] -= value;
    }
}

/// Largest `α ≤ cap` with `v + α dv` in the (closed) cone, over cone rows.
pub(crate) fn max_step<T: RealField + Copy>(
    con: &Constraints<'_, T>,
    v: &[T],
    dv: &[T],
    cap: T,
) -> T {
    let d = con.dims;
    let mut alpha = cap;
    for k in 0..d.soc_start() - d.ineq_start() {
        let row = d.ineq_start() + k;
        if con.nonneg_active(k) && dv[row] < T::zero() {
            let limit = -v[row] / dv[row];
            if limit < alpha {
                alpha = limit;
            }
        }
    }
    for (row, sd, _) in soc_blocks(con) {
        let limit = soc_max_step(&v[row..row + sd], &dv[row..row + sd]);
        if limit < alpha {
            alpha = limit;
        }
    }
    if alpha > T::zero() {
        alpha
    } else {
        T::zero()
    }
}

/// Largest `α ≥ 0` with `v + α d` in the second-order cone (`max_value` if unlimited).
/// Solves `(v₀ + α d₀)² − ‖v₁ + α d₁‖² = 0` for the first positive root.
fn soc_max_step<T: RealField + Copy>(v: &[T], d: &[T]) -> T {
    let unlimited = T::max_value().unwrap_or_else(|| nalgebra::convert(1e30));
    let a = d[0] * d[0] - dot(&d[1..], &d[1..]);
    let b = v[0] * d[0] - dot(&v[1..], &d[1..]);
    let c = soc_residual(v);
    let mut best = unlimited;
    let mut consider = |root: T| {
        if root > T::zero() && root < best {
            best = root;
        }
    };
    // a α² + 2 b α + c = 0.
    let eps = T::default_epsilon();
    if a.abs() <= eps * (b.abs() + c.abs()) {
        if b < T::zero() {
            consider(-c / (b + b));
        }
    } else {
        let disc = b * b - a * c;
        if disc >= T::zero() {
            let root = disc.sqrt();
            let qq = if b >= T::zero() {
                -(b + root)
            } else {
                -(b - root)
            };
            if qq != T::zero() {
                consider(qq / a);
                consider(c / qq);
            }
        }
    }
    // The head must stay non-negative as well.
    if d[0] < T::zero() {
        consider(-v[0] / d[0]);
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::qcqp::dims::Dims;
    use crate::qcqp::problem::ProblemRef;

    /// `n = 1`, `−1 ≤ x ≤ 1`, one quadratic constraint of rank 2: rows `[upper, lower, cone of
    /// dimension 4]`, `m = 6`.
    const DIMS: Dims = Dims {
        n: 1,
        n_eq: 0,
        n_ineq: 0,
        n_quad: 1,
        rank: 2,
    };

    /// Runs `f` on the fixture's constraints.
    fn with_constraints<R>(f: impl FnOnce(&Constraints<'_, f64>) -> R) -> R {
        with_upper_bound(1.0, f)
    }

    /// Runs `f` on the fixture's constraints with the upper bound `upper` (`+∞`: none).
    fn with_upper_bound<R>(upper: f64, f: impl FnOnce(&Constraints<'_, f64>) -> R) -> R {
        let mut p = [1.0];
        let mut problem = ProblemRef {
            dims: DIMS,
            p: &mut p,
            q: &[0.0],
            a: &[],
            b: &[],
            g: &[],
            h: &[],
            lower: &[-1.0],
            upper: &[upper],
            quad_l: &[1.0, 0.5],
            quad_q: &[0.0],
            quad_r: &[-1.0],
        };
        let (_, con) = problem.split();
        f(&con)
    }

    /// An interior `s` and `z`: positive bound rows, cones `t > ‖u‖`.
    const S: [f64; 6] = [0.5, 1.5, 2.0, 0.5, -0.3, 0.8];
    const Z: [f64; 6] = [2.0, 0.25, 1.5, -0.2, 0.6, 0.1];

    fn scaling_of(s: &[f64; 6], z: &[f64; 6]) -> Option<([f64; 6], [f64; 1], [f64; 6])> {
        with_constraints(|con| {
            let (mut w, mut eta, mut lambda) = ([0.0; 6], [0.0; 1], [0.0; 6]);
            compute_scaling(con, s, z, &mut w, &mut eta, &mut lambda).then_some((w, eta, lambda))
        })
    }

    #[test]
    fn the_nt_scaling_maps_z_and_s_to_the_same_point() {
        let (w, eta, lambda) = scaling_of(&S, &Z).expect("interior point");
        let (mut wz, mut winv_s) = ([0.0; 6], [0.0; 6]);
        with_constraints(|con| {
            let scaling = Scaling { w: &w, eta: &eta };
            w_mul(con, &scaling, &Z, &mut wz, false);
            w_mul(con, &scaling, &S, &mut winv_s, true);
        });
        for row in 0..6 {
            assert!((wz[row] - lambda[row]).abs() < 1e-14, "W z, row {row}");
            assert!(
                (winv_s[row] - lambda[row]).abs() < 1e-14,
                "W⁻¹ s, row {row}"
            );
        }
        // On the bound rows λ = √(s z).
        assert!((lambda[0] - 1.0).abs() < 1e-15 && (lambda[1] - 0.375f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn a_point_on_or_outside_a_bound_rows_boundary_has_no_scaling() {
        for (row, value) in [(0, 0.0), (1, 0.0), (0, -0.5), (1, -1e-3)] {
            let mut s = S;
            s[row] = value;
            assert!(scaling_of(&s, &Z).is_none(), "s[{row}] = {value}");
            let mut z = Z;
            z[row] = value;
            assert!(scaling_of(&S, &z).is_none(), "z[{row}] = {value}");
        }
    }

    #[test]
    fn a_point_on_or_outside_a_cones_boundary_has_no_scaling() {
        // On the boundary (t = ‖u‖, exactly: tᵀJt = 0), outside it (t < ‖u‖) and in the negative cone (t < −‖u‖,
        // where tᵀJt is positive but t is not in the cone).
        for cone in [
            [1.0, 1.0, 0.0, 0.0],
            [0.4, 0.3, 0.4, 0.0],
            [-2.0, 0.3, 0.4, 0.0],
        ] {
            let mut s = S;
            s[2..].copy_from_slice(&cone);
            assert!(scaling_of(&s, &Z).is_none(), "s cone {cone:?}");
            let mut z = Z;
            z[2..].copy_from_slice(&cone);
            assert!(scaling_of(&S, &z).is_none(), "z cone {cone:?}");
        }
    }

    /// The row of an absent bound has no scaling (`w = 0`, `λ = 0`), and `W`, `W⁻¹` and the
    /// Jordan division by `λ` leave it zero whatever `v` holds there (`v / 0` would be
    /// infinite).
    #[test]
    fn the_row_of_an_absent_bound_stays_zero_under_the_scaling() {
        with_upper_bound(f64::INFINITY, |con| {
            let (mut s, mut z) = (S, Z);
            s[0] = 0.0;
            z[0] = 0.0;
            let (mut w, mut eta, mut lambda) = ([0.0; 6], [0.0; 1], [0.0; 6]);
            assert!(compute_scaling(con, &s, &z, &mut w, &mut eta, &mut lambda));
            assert_eq!((w[0], lambda[0]), (0.0, 0.0));
            let scaling = Scaling { w: &w, eta: &eta };
            let v = [1.0; 6];
            for inverse in [false, true] {
                let mut out = [f64::NAN; 6];
                w_mul(con, &scaling, &v, &mut out, inverse);
                assert_eq!(out[0], 0.0, "inverse {inverse}");
                assert!(out[1..].iter().all(|x| x.is_finite() && *x != 0.0));
            }
            // λ ∘ out = v: zero on the absent row (λ = 0 there), finite elsewhere.
            let mut out = [f64::NAN; 6];
            jordan_div(con, &lambda, &v, &mut out);
            assert_eq!(out[0], 0.0);
            assert!(out[1..].iter().all(|x| x.is_finite()));
        });
    }

    /// The step to a cone's boundary, checked against the roots of `(v₀ + α d₀)² = ‖v₁ + α d₁‖²`
    /// worked by hand: the first positive root of a proper quadratic, of the linear equation
    /// left when `d` lies on the cone's surface (`d₀² = ‖d₁‖²`), none when the ray stays
    /// inside (also from the boundary itself, moving inward).
    #[test]
    fn the_step_to_a_cones_boundary_is_the_first_positive_root() {
        // 0.75 α² − 4 α + 4 = 0: α = 4/3 or 4; the head reaches 0 at α = 2.
        let alpha: f64 = soc_max_step(&[2.0, 0.0, 0.0], &[-1.0, 0.5, 0.0]);
        assert!((alpha - 4.0 / 3.0).abs() < 1e-15, "{alpha}");
        // d on the surface: (2 − α)² − α² = 4 − 4α, α = 1 (the head's limit is 2).
        assert_eq!(soc_max_step(&[2.0, 0.0, 0.0], &[-1.0, 1.0, 0.0]), 1.0);
        let unlimited = f64::MAX;
        // Inside for every α > 0: d in the cone, from inside and from the boundary.
        assert_eq!(soc_max_step(&[2.0, 0.0, 0.0], &[1.0, 0.5, 0.0]), unlimited);
        assert_eq!(soc_max_step(&[1.0, 1.0, 0.0], &[1.0, 0.0, 0.0]), unlimited);
        // d on the surface, b > 0: (2 + α)² − (1 + α)² = 3 + 2α stays positive.
        assert_eq!(soc_max_step(&[2.0, 1.0, 0.0], &[1.0, 1.0, 0.0]), unlimited);
    }
}

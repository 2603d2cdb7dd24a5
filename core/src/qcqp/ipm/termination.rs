//! Residuals and termination: the residuals, objectives and norms of an iterate
//! ([`measure`]), the stopping tests (solved, primal and dual infeasible, at the settings'
//! tolerances or the reduced ones), and the [`Info`] an iteration ends with.

use super::c;
use super::layout::Vectors;
use crate::qcqp::cones::complementarity;
use crate::qcqp::linalg::{dot, fill, is_nan, symv_upper};
use crate::qcqp::problem::Constraints;
use crate::qcqp::settings::Settings;
use crate::qcqp::status::{Info, Status};
#[cfg(feature = "active-set")]
use crate::qcqp::working_set;
use nalgebra::RealField;

/// Residuals and objective values of the current iterate.
#[derive(Clone, Copy)]
pub(super) struct Measures<T> {
    pub(super) r_tau: T,
    pub(super) mu: T,
    pub(super) pobj: T,
    pub(super) dobj: T,
    pub(super) pres: T,
    pub(super) dres: T,
    pub(super) pres_scale: T,
    pub(super) dres_scale: T,
    pub(super) qx: T,
    pub(super) bz: T,
    pub(super) norm_atz: T,
    pub(super) norm_ax_s: T,
    pub(super) norm_x: T,
    pub(super) norm_z: T,
    pub(super) norm_px: T,
}

pub(super) struct State<T> {
    pub(super) tau: T,
    pub(super) kappa: T,
    /// `‖b_c‖∞`, `‖q‖∞` and `‖P‖∞` (largest entry), fixed for the solve.
    pub(super) norm_bc: T,
    pub(super) norm_q: T,
    pub(super) norm_p: T,
}

/// The stopping tolerances (primal abs, rel, dual abs, rel, gap abs, rel): the settings', or
/// all `t` for `Some(t)`.
pub(super) fn tolerances<T: RealField + Copy>(
    st: &Settings<T>,
    reduced: Option<T>,
) -> (T, T, T, T, T, T) {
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
pub(super) fn converged<T: RealField + Copy>(
    mm: &Measures<T>,
    st: &Settings<T>,
    reduced: Option<T>,
) -> bool {
    let (pa, pr, da, dr, ga, gr) = tolerances(st, reduced);
    let gap = (mm.pobj - mm.dobj).abs();
    let gap_scale = mm.pobj.abs().min(mm.dobj.abs());
    mm.pres <= pa + pr * mm.pres_scale
        && mm.dres <= da + dr * mm.dres_scale
        && (gap <= ga || gap <= gr * gap_scale)
}

pub(super) fn primal_infeasible<T: RealField + Copy>(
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
pub(super) fn dual_infeasible<T: RealField + Copy>(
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

/// `max(best, |x|)` with [`norm_inf`]'s NaN propagation (a NaN `x` sticks).
#[inline]
pub(super) fn max_abs<T: RealField + Copy>(best: T, x: T) -> T {
    let a = x.abs();
    if a > best || is_nan(a) {
        a
    } else {
        best
    }
}

/// Residuals, objectives and norms at the current iterate (fills `px`, `rx`, `rz`, `tmp_n`, `tmp_a`).
pub(super) fn measure<T: RealField + Copy>(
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

/// Scaled residual size used to notice a step that ruins a good point.
pub(super) fn residual_quality<T: RealField + Copy>(mm: &Measures<T>) -> T {
    (mm.pres / (T::one() + mm.pres_scale)).max(mm.dres / (T::one() + mm.dres_scale))
}

pub(super) fn infinity<T: RealField + Copy>() -> T {
    T::one() / T::zero()
}

pub(super) fn finish<T: RealField + Copy>(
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
        newton_steps: 0,
    }
}

/// Ends the iteration early: `AlmostSolved` or a loose certificate at `reduced_tol`, else `fallback`.
#[allow(clippy::too_many_arguments)]
pub(super) fn stop_early<T: RealField + Copy>(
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

/// Turns the embedding's iterate into the solution `x/τ, z/τ, s/τ`.
pub(super) fn unscale_all<T: RealField + Copy>(vec: &mut Vectors<'_, T>, st: &State<T>) {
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
pub(super) fn normalise_certificate<T: RealField + Copy>(v: &mut [T], value: T) {
    if value > T::zero() {
        let inv = T::one() / value;
        for x in v.iter_mut() {
            *x *= inv;
        }
    }
}

#[cfg(feature = "active-set")]
/// Whether a point with KKT error `e` meets the stopping tolerances (`reduced`: all `t`).
pub(super) fn meets_tolerances<T: RealField + Copy>(
    settings: &Settings<T>,
    reduced: Option<T>,
    e: &working_set::KktError<T>,
    bc_norm: T,
    q_norm: T,
) -> bool {
    let (pa, pr, da, dr, ga, gr) = tolerances(settings, reduced);
    e.primal <= pa + pr * bc_norm
        && e.dual <= da + dr * q_norm
        && (e.gap <= ga || e.gap <= gr * e.objective.abs())
}

#[cfg(test)]
mod tests {
    //! The stopping tests at their thresholds: each condition just inside (a factor 0.9) and
    //! just outside (1.1) its tolerance, with scales far from 1 so that a tolerance scaled
    //! wrongly (divided, added) moves the threshold by orders of magnitude.
    use super::*;

    /// Settings with distinct tolerances: primal 1e-8/2e-8, dual 3e-8/4e-8, gap 5e-8/6e-8,
    /// infeasibility 7e-8/8e-8 (absolute/relative).
    fn settings() -> Settings<f64> {
        Settings::default()
            .with_primal_tolerance(1e-8, 2e-8)
            .with_dual_tolerance(3e-8, 4e-8)
            .with_gap_tolerance(5e-8, 6e-8)
            .with_infeasible_tolerance(7e-8, 8e-8)
    }

    /// A converged iterate: zero residuals and gap, primal scale 100, dual scale 1000,
    /// objectives −50; no certificate.
    fn measures() -> Measures<f64> {
        Measures {
            r_tau: 0.0,
            mu: 0.0,
            pobj: -50.0,
            dobj: -50.0,
            pres: 0.0,
            dres: 0.0,
            pres_scale: 100.0,
            dres_scale: 1000.0,
            qx: 0.0,
            bz: 0.0,
            norm_atz: 0.0,
            norm_ax_s: 0.0,
            norm_x: 1.0,
            norm_z: 1.0,
            norm_px: 0.0,
        }
    }

    #[test]
    fn converged_holds_each_residual_to_its_scaled_tolerance() {
        let st = settings();
        assert!(converged(&measures(), &st, None));
        let primal = 1e-8 + 2e-8 * 100.0;
        let dual = 3e-8 + 4e-8 * 1000.0;
        for (factor, expected) in [(0.9, true), (1.1, false)] {
            let mm = Measures {
                pres: factor * primal,
                ..measures()
            };
            assert_eq!(converged(&mm, &st, None), expected, "primal × {factor}");
            let mm = Measures {
                dres: factor * dual,
                ..measures()
            };
            assert_eq!(converged(&mm, &st, None), expected, "dual × {factor}");
            // The gap against the smaller objective's size (50): 6e-8 · 50 = 3e-6.
            let mm = Measures {
                dobj: -50.0 - factor * 3e-6,
                ..measures()
            };
            assert_eq!(
                converged(&mm, &st, None),
                expected,
                "relative gap × {factor}"
            );
            // Objectives near 0: the absolute gap tolerance.
            let mm = Measures {
                pobj: 0.0,
                dobj: -factor * 5e-8,
                ..measures()
            };
            assert_eq!(
                converged(&mm, &st, None),
                expected,
                "absolute gap × {factor}"
            );
            // The reduced tolerance replaces all six: 1e-3 (1 + 100) on the primal residual.
            let mm = Measures {
                pres: factor * 1e-3 * 101.0,
                ..measures()
            };
            assert_eq!(
                converged(&mm, &st, Some(1e-3)),
                expected,
                "reduced × {factor}"
            );
        }
    }

    #[test]
    fn a_primal_infeasibility_certificate_needs_a_clear_separation() {
        let st = settings();
        // bᵀz = −1 with ‖z‖ = 1e6: 7e-8 · 1e6 = 0.07 ≤ 1; ‖Aᵀz‖ against 8e-8 · 1.
        let cert = Measures {
            bz: -1.0,
            norm_z: 1e6,
            ..measures()
        };
        assert!(primal_infeasible(&cert, &st, None));
        for (factor, expected) in [(0.9, true), (1.1, false)] {
            let mm = Measures {
                norm_atz: factor * 8e-8,
                ..cert
            };
            assert_eq!(
                primal_infeasible(&mm, &st, None),
                expected,
                "Aᵀz × {factor}"
            );
            // −bᵀz = 1 against 7e-8 ‖z‖.
            let mm = Measures {
                norm_z: factor / 7e-8,
                ..cert
            };
            assert_eq!(
                primal_infeasible(&mm, &st, None),
                expected,
                "‖z‖ × {factor}"
            );
        }
        let mm = Measures { bz: 1.0, ..cert };
        assert!(!primal_infeasible(&mm, &st, None), "bᵀz > 0");
    }

    #[test]
    fn a_dual_infeasibility_certificate_needs_a_clear_descent_direction() {
        let st = settings();
        // qᵀx = −1 with ‖x‖ = 1e6, ‖P‖ = 10: each part against 8e-8 (·10·1e6 for Px).
        let cert = Measures {
            qx: -1.0,
            norm_x: 1e6,
            ..measures()
        };
        assert!(dual_infeasible(&cert, &st, 0.0, 10.0, None));
        for (factor, expected) in [(0.9, true), (1.1, false)] {
            let mm = Measures {
                norm_ax_s: factor * 8e-8,
                ..cert
            };
            assert_eq!(
                dual_infeasible(&mm, &st, 0.0, 10.0, None),
                expected,
                "Ax + s × {factor}"
            );
            // ‖Px‖ against rel·|qᵀx| = 8e-8 (the tighter of the two here).
            assert_eq!(
                dual_infeasible(&cert, &st, factor * 8e-8, 10.0, None),
                expected,
                "Px × {factor}"
            );
            // ‖Px‖ against rel·‖P‖·‖x‖ where that is the tighter: ‖x‖ = 1, ‖P‖ = 0.5.
            let small = Measures {
                norm_x: 1.0,
                ..cert
            };
            assert_eq!(
                dual_infeasible(&small, &st, factor * 8e-8 * 0.5, 0.5, None),
                expected,
                "Px vs ‖P‖‖x‖ × {factor}"
            );
            // −qᵀx = 1 against 7e-8 ‖x‖.
            let mm = Measures {
                norm_x: factor / 7e-8,
                ..cert
            };
            assert_eq!(
                dual_infeasible(&mm, &st, 0.0, 10.0, None),
                expected,
                "‖x‖ × {factor}"
            );
        }
        let mm = Measures { qx: 1.0, ..cert };
        assert!(!dual_infeasible(&mm, &st, 0.0, 10.0, None), "qᵀx > 0");
    }

    #[test]
    fn measure_scales_the_embedding_by_tau() {
        // n = 2, one equality, box bounds: m = 5 rows. An iterate of the homogeneous embedding
        // with τ = 2: every residual and scale is the embedding's divided by τ (a τ that
        // multiplied instead, or a remainder, would be off by τ² or wrap).
        use crate::qcqp::ipm::layout::carve_workspace;
        use crate::qcqp::problem::fixtures::BoxedEquality;
        let dims = BoxedEquality::DIMS;
        let q = BoxedEquality::Q;
        let mut fixture = BoxedEquality::new();
        let mut problem = fixture.problem();
        let mut buf = [0.0; 256];
        assert!(buf.len() >= dims.workspace_len());
        let (p, con) = problem.split();
        let (mut vec, _) = carve_workspace(dims, &mut buf);
        con.conic_rhs(vec.bc);
        let tau = 2.0;
        let st = State {
            tau,
            kappa: 0.5,
            norm_bc: 1.0,
            norm_q: 1.0,
            norm_p: 3.0,
        };
        // Two iterates: in the first ‖s‖ and ‖Px‖ set the scales, in the second ‖A_c x‖ and
        // ‖A_cᵀz‖ do.
        let iterates = [
            (
                [0.8, 1.6],
                [0.3, 0.2, 0.1, 0.4, 0.05],
                [0.0, 1.1, 0.5, 2.9, 3.7],
            ),
            (
                [4.8, 1.6],
                [12.0, 0.2, 0.1, 0.4, 0.05],
                [0.0, 1.1, 0.5, 0.9, 0.7],
            ),
        ];
        for (x, z, s) in iterates {
            vec.x.copy_from_slice(&x);
            vec.z.copy_from_slice(&z);
            vec.s.copy_from_slice(&s);
            let mm = measure(p, &con, &mut vec, &st, 4);
            // By hand: A_c = [A; I; −I], b_c = [b; u; −l].
            let bc = [0.5, 1.0, 1.0, 1.0, 1.0];
            let ax = [x[0] + x[1], x[0], x[1], -x[0], -x[1]];
            let atz = [z[0] + z[1] - z[3], z[0] + z[2] - z[4]];
            let px = [2.0 * x[0], 3.0 * x[1]];
            let inf = |v: &[f64]| v.iter().fold(0.0f64, |m, e| m.max(e.abs()));
            let rz: [f64; 5] = core::array::from_fn(|i| ax[i] + s[i] - bc[i] * tau);
            let rx: [f64; 2] = core::array::from_fn(|i| px[i] + atz[i] + q[i] * tau);
            let close = |got: f64, want: f64, what: &str| {
                assert!(
                    (got - want).abs() <= 1e-12 * (1.0 + want.abs()),
                    "{what}: {got} vs {want}"
                );
            };
            close(mm.pres, inf(&rz) / tau, "pres");
            close(mm.dres, inf(&rx) / tau, "dres");
            let pres_scale = 1.0f64.max(inf(&ax) / tau).max(inf(&s) / tau);
            let dres_scale = 1.0f64.max(inf(&px) / tau).max(inf(&atz) / tau);
            assert!(pres_scale > 1.0 && dres_scale > 1.0);
            close(mm.pres_scale, pres_scale, "pres_scale");
            close(mm.dres_scale, dres_scale, "dres_scale");
            let xpx = x[0] * px[0] + x[1] * px[1];
            let qx = q[0] * x[0] + q[1] * x[1];
            let bz: f64 = (0..5).map(|i| bc[i] * z[i]).sum();
            close(mm.qx, qx, "qx");
            close(mm.bz, bz, "bz");
            close(mm.pobj, (0.5 * xpx / tau + qx) / tau, "pobj");
            close(mm.dobj, (-0.5 * xpx / tau - bz) / tau, "dobj");
            close(mm.r_tau, qx + bz + 0.5 + xpx / tau, "r_tau");
            let sz: f64 = (0..5).map(|i| s[i] * z[i]).sum();
            close(mm.mu, (sz + tau * 0.5) / 5.0, "mu");
            close(mm.norm_x, inf(&x), "norm_x");
            close(mm.norm_z, inf(&z), "norm_z");
            close(mm.norm_px, inf(&px), "norm_px");
            close(mm.norm_atz, inf(&atz), "norm_atz");
            let ax_s: [f64; 5] = core::array::from_fn(|i| ax[i] + s[i]);
            close(mm.norm_ax_s, inf(&ax_s), "norm_ax_s");
        }
    }

    #[test]
    fn finish_reports_the_iterate_and_an_infinite_objective_for_a_certificate() {
        let mm = Measures {
            pobj: -50.0,
            dobj: -49.0,
            pres: 1e-3,
            dres: 2e-3,
            mu: 0.5,
            ..measures()
        };
        let info = finish(Status::Solved, 7, &mm, 3, 0.0);
        assert_eq!(
            (info.status, info.iterations, info.regularized_pivots),
            (Status::Solved, 7, 3)
        );
        assert_eq!(
            (info.objective, info.dual_objective, info.gap),
            (-50.0, -49.0, 1.0)
        );
        assert_eq!(
            (info.primal_residual, info.dual_residual, info.mu),
            (1e-3, 2e-3, 0.5)
        );
        assert!(!info.polished && !info.active_set && info.newton_steps == 0);
        let primal = finish(Status::PrimalInfeasible, 7, &mm, 0, 0.0).objective;
        let dual = finish(Status::DualInfeasible, 7, &mm, 0, 0.0).objective;
        assert_eq!((primal, dual), (f64::INFINITY, f64::NEG_INFINITY));
    }

    #[test]
    fn stop_early_unscales_or_normalises_what_it_reports() {
        // The iterate x = (2, 4), z = s = (1, …) of a 2-variable problem with box bounds
        // (m = 4), τ = 2; each branch of the early stop at reduced_tol (f64: 5e-5).
        use crate::qcqp::dims::Dims;
        use crate::qcqp::ipm::layout::carve_workspace;
        let dims = Dims {
            n: 2,
            n_eq: 0,
            n_ineq: 0,
            n_quad: 0,
            rank: 0,
        };
        let mut buf = [0.0; 128];
        assert!(buf.len() >= dims.workspace_len());
        let st = |tau: f64| State {
            tau,
            kappa: 0.0,
            norm_bc: 1.0,
            norm_q: 1.0,
            norm_p: 1.0,
        };
        let far = Measures {
            pres: 1.0,
            ..measures()
        };
        let settings = settings();
        let run = |buf: &mut [f64], mm: &Measures<f64>, tau: f64, fallback: Status| {
            let (mut vec, _) = carve_workspace(dims, buf);
            vec.x.copy_from_slice(&[2.0, 4.0]);
            vec.z.fill(1.0);
            vec.s.fill(1.0);
            let info = stop_early(&mut vec, &st(tau), mm, &settings, 0.0, 9, 0, fallback);
            (info.status, [vec.x[0], vec.x[1]], vec.z[0], vec.s[0])
        };
        // Converged at the reduced tolerance: x/τ, z/τ, s/τ.
        let (status, x, z, s) = run(&mut buf, &measures(), 2.0, Status::MaxIterations);
        assert_eq!(
            (status, x, z, s),
            (Status::AlmostSolved, [1.0, 2.0], 0.5, 0.5)
        );
        // Neither converged nor a certificate: the best estimate, unscaled, and the fallback
        // status; with τ = 0 or ∞ there is nothing to unscale by.
        let (status, x, z, _) = run(&mut buf, &far, 2.0, Status::MaxIterations);
        assert_eq!((status, x, z), (Status::MaxIterations, [1.0, 2.0], 0.5));
        for tau in [0.0, f64::INFINITY] {
            let (status, x, _, _) = run(&mut buf, &far, tau, Status::NumericalError);
            assert_eq!(
                (status, x),
                (Status::NumericalError, [2.0, 4.0]),
                "τ = {tau}"
            );
        }
        // A primal certificate with bᵀz = −4: z scaled to bᵀz = −1, x untouched.
        let primal = Measures { bz: -4.0, ..far };
        let (status, x, z, _) = run(&mut buf, &primal, 2.0, Status::MaxIterations);
        assert_eq!((status, x, z), (Status::PrimalInfeasible, [2.0, 4.0], 0.25));
        // A dual certificate with qᵀx = −4: x scaled to qᵀx = −1.
        let dual = Measures { qx: -4.0, ..far };
        let (status, x, z, _) = run(&mut buf, &dual, 2.0, Status::MaxIterations);
        assert_eq!((status, x, z), (Status::DualInfeasible, [0.5, 1.0], 1.0));
    }

    #[cfg(feature = "active-set")]
    #[test]
    fn meets_tolerances_holds_each_kkt_error_to_its_scaled_tolerance() {
        // The active set's acceptance: ‖b_c‖ = 100, ‖q‖ = 1000, objective −50.
        let st = settings();
        let ok = working_set::KktError {
            primal: 0.0,
            dual: 0.0,
            gap: 0.0,
            objective: -50.0,
        };
        assert!(meets_tolerances(&st, None, &ok, 100.0, 1000.0));
        for (factor, expected) in [(0.9, true), (1.1, false)] {
            let primal = working_set::KktError {
                primal: factor * (1e-8 + 2e-8 * 100.0),
                ..ok
            };
            let dual = working_set::KktError {
                dual: factor * (3e-8 + 4e-8 * 1000.0),
                ..ok
            };
            let relative_gap = working_set::KktError {
                gap: factor * 6e-8 * 50.0,
                ..ok
            };
            let absolute_gap = working_set::KktError {
                gap: factor * 5e-8,
                objective: 0.0,
                ..ok
            };
            let reduced = working_set::KktError {
                primal: factor * 1e-3 * 101.0,
                ..ok
            };
            let meets =
                |e: &working_set::KktError<f64>, r| meets_tolerances(&st, r, e, 100.0, 1000.0);
            assert_eq!(meets(&primal, None), expected, "primal × {factor}");
            assert_eq!(meets(&dual, None), expected, "dual × {factor}");
            assert_eq!(
                meets(&relative_gap, None),
                expected,
                "relative gap × {factor}"
            );
            assert_eq!(
                meets(&absolute_gap, None),
                expected,
                "absolute gap × {factor}"
            );
            assert_eq!(meets(&reduced, Some(1e-3)), expected, "reduced × {factor}");
        }
    }

    #[test]
    fn residual_quality_is_the_larger_relative_residual() {
        let mm = Measures {
            pres: 2.0,
            dres: 5.0,
            pres_scale: 3.0,
            dres_scale: 9.0,
            ..measures()
        };
        assert_eq!(residual_quality(&mm), 0.5);
        let mm = Measures { pres: 8.0, ..mm };
        assert_eq!(residual_quality(&mm), 2.0);
    }

    #[test]
    fn a_certificate_is_scaled_to_an_inner_product_of_minus_one() {
        let mut v = [2.0, -4.0];
        normalise_certificate(&mut v, 4.0);
        assert_eq!(v, [0.5, -1.0]);
        // Not a certificate (value ≤ 0): left as it is.
        normalise_certificate(&mut v, -1.0);
        assert_eq!(v, [0.5, -1.0]);
        normalise_certificate(&mut v, 0.0);
        assert_eq!(v, [0.5, -1.0]);
        assert_eq!(max_abs(1.0, -3.0), 3.0);
        assert_eq!(max_abs(3.0, 1.0), 3.0);
        assert!(max_abs(1.0, f64::NAN).is_nan() && max_abs(f64::NAN, 1.0).is_nan());
    }
}

//! The step: the starting point ([`starting_point`]), the Newton direction of the embedding for
//! a complementarity right-hand side ([`direction`]), Mehrotra's predictor–corrector built from
//! it ([`predictor_corrector`]), and the largest step inside the cones ([`step_limit`]).

use super::c;
use super::layout::Vectors;
use super::termination::Measures;
use super::termination::State;
use super::Start;
use crate::qcqp::cones::{
    jordan_div, jordan_mul, max_step, shift_into_interior, sub_identity, w_mul, Scaling,
};
use crate::qcqp::kkt::KktSystem;
use crate::qcqp::linalg::{copy, dot, fill, symv_upper};
use crate::qcqp::problem::Constraints;
use crate::qcqp::settings::Settings;
use nalgebra::RealField;

/// The Newton direction for complementarity right-hand side `d_s` (in `vec.d_s`), `d_κ`, and
/// residual weight `weight` (1 − σ): fills `dx`, `dz`, `ds`, returns `(Δτ, Δκ)`.
#[allow(clippy::too_many_arguments)]
pub(super) fn direction<T: RealField + Copy, K: KktSystem<T>>(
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
    // The solve's (x2, z2) go straight into (Δx, Δz), which then get their Δτ part in place.
    kkt.solve(
        p, con, &scaling, settings, vec.rhs_x, vec.rhs_z, vec.dx, vec.dz,
    );
    // Δτ = (w r_τ − d_κ/τ + (q + 2Px/τ)ᵀx2 + b_cᵀz2) / (‖x1 − x/τ‖²_P + ‖W z1‖² + κ/τ).
    let tau = st.tau;
    let two = c::<T>(2.0);
    let num = weight * r_tau - d_kappa / tau
        + dot(con.q, vec.dx)
        + two * dot(vec.px, vec.dx) / tau
        + dot(vec.bc, vec.dz);
    let d_tau = num / tau_den;
    for i in 0..d.n {
        vec.dx[i] += d_tau * vec.x1[i];
    }
    for i in 0..m {
        vec.dz[i] += d_tau * vec.z1[i];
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
pub(super) fn step_limit<T: RealField + Copy>(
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

pub(super) fn set_identity_scaling<T: RealField + Copy>(
    con: &Constraints<'_, T>,
    w: &mut [T],
    eta: &mut [T],
) {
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

/// The iteration's starting point for `start` (see [`Start`]): `x, z, s` in `vec`, pushed into
/// the cones' interior. Returns the regularised pivots of the cold start's factorisation, `None`
/// when that factorisation fails.
pub(super) fn starting_point<T: RealField + Copy, K: KktSystem<T>>(
    p: &mut [T],
    con: &Constraints<'_, T>,
    vec: &mut Vectors<'_, T>,
    kkt: &mut K,
    settings: &Settings<T>,
    start: Start,
) -> Option<usize> {
    let d = con.dims;
    let (n, ne, m) = (d.n, d.n_eq, d.m());
    let one = T::one();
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
            let r = ok?;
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
            Some(r)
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
            Some(0)
        }
    }
}

/// The `τ` direction, Mehrotra's predictor (affine) step and its corrector at the factored KKT
/// system: leaves the corrector's `Δx, Δz, Δs` in `vec` and returns `(Δτ, Δκ, α_aff, σ)`.
pub(super) fn predictor_corrector<T: RealField + Copy, K: KktSystem<T>>(
    p_read: &[T],
    con: &Constraints<'_, T>,
    vec: &mut Vectors<'_, T>,
    kkt: &mut K,
    settings: &Settings<T>,
    st: &State<T>,
    mm: &Measures<T>,
) -> (T, T, T, T) {
    let d = con.dims;
    let (n, ne, m) = (d.n, d.n_eq, d.m());
    let one = T::one();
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
            st,
            mm.r_tau,
            tk,
            one,
            tau_den,
        );
        let alpha_aff = step_limit(con, vec, st, dt_a, dk_a);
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
            st,
            mm.r_tau,
            d_kappa,
            one - sigma,
            tau_den,
        );
        (dt, dk, alpha_aff, sigma)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::qcqp::cones::compute_scaling;
    use crate::qcqp::ipm::instrumented::{Faults, Instrumented};
    use crate::qcqp::ipm::layout::carve_workspace;
    use crate::qcqp::problem::fixtures::{BoxedEquality, TwoCones};

    /// The step limit is the cones' (0.5 here: a bound row's slack 1 moving by −2), cut by `τ`
    /// and `κ` only where they decrease: a zero `Δτ` or `Δκ` (a direction that leaves them
    /// as they are, `+0.0` exactly) limits nothing, where `−τ/Δτ` would be `−∞`.
    #[test]
    fn tau_and_kappa_limit_the_step_only_where_they_decrease() {
        let dims = BoxedEquality::DIMS;
        let mut fixture = BoxedEquality::new();
        let mut problem = fixture.problem();
        let mut buf = [0.0; 256];
        assert!(buf.len() >= dims.workspace_len());
        let (_, con) = problem.split();
        let (vec, _) = carve_workspace(dims, &mut buf);
        vec.s.copy_from_slice(&[0.0, 1.0, 1.0, 1.0, 1.0]);
        vec.z.copy_from_slice(&[0.0, 1.0, 1.0, 1.0, 1.0]);
        vec.ds.copy_from_slice(&[0.0, 0.0, -2.0, 0.0, 1.0]);
        vec.dz.copy_from_slice(&[0.0, 0.0, 0.0, 0.5, 0.0]);
        let st = State {
            tau: 2.0,
            kappa: 0.5,
            norm_bc: 1.0,
            norm_q: 1.0,
            norm_p: 3.0,
        };
        let limit = |d_tau: f64, d_kappa: f64| step_limit(&con, &vec, &st, d_tau, d_kappa);
        assert_eq!(limit(0.0, 0.0), 0.5);
        assert_eq!(limit(1.0, 3.0), 0.5);
        assert_eq!(limit(-1.0, -0.5), 0.5);
        assert_eq!(limit(-8.0, 0.0), 0.25);
        assert_eq!(limit(0.0, -4.0), 0.125);
        assert_eq!(limit(-16.0, -2.0), 0.125);
    }

    /// A warm start keeps the given `x`, takes the slacks it implies, `s = b_c − A_c x` on
    /// every row (none is moved: `x` is well inside), and starts the duals at the identity of
    /// each cone: 1 on the bound rows, `(1, 0, 0)` on each second-order cone.
    #[test]
    fn a_warm_start_takes_the_slacks_of_its_point_and_unit_duals() {
        let mut fixture = TwoCones::new();
        let mut problem = fixture.problem();
        let mut buf = [0.0; 512];
        assert!(buf.len() >= TwoCones::DIMS.workspace_len());
        let (p, con) = problem.split();
        let (mut vec, mut kkt) = carve_workspace(TwoCones::DIMS, &mut buf);
        let x = [0.2, -0.3];
        vec.x.copy_from_slice(&x);
        con.conic_rhs(vec.bc);
        let settings = Settings::<f64>::default();
        let pivots = starting_point(p, &con, &mut vec, &mut kkt, &settings, Start::WarmPrimal);
        assert_eq!(pivots, Some(0));
        assert_eq!(vec.x, &x[..]);
        // Bound rows by hand: 1 − x (upper), 1 + x (lower).
        assert_eq!(&vec.s[..4], &[0.8, 1.3, 1.2, 0.7]);
        let mut a_x = [0.0; 10];
        con.mul(&x, &mut a_x);
        for row in 0..10 {
            assert_eq!(vec.s[row], vec.bc[row] - a_x[row], "s, row {row}");
        }
        assert_eq!(
            &vec.z[..],
            &[1.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0]
        );
    }

    /// One predictor–corrector step solves three systems: the `τ` direction and the corrector
    /// with the full refinement budget, the affine (predictor) direction, which only sets the
    /// centring, with `refine_steps_predictor`, at most the full one.
    #[test]
    fn the_affine_direction_gets_the_predictors_refinement_budget() {
        let dims = BoxedEquality::DIMS;
        for (full, predictor, expected) in [(3, 1, [3, 1, 3]), (2, 5, [2, 2, 2])] {
            let settings = Settings::<f64>::default()
                .with_refine_steps(full)
                .with_refine_steps_predictor(predictor);
            let mut fixture = BoxedEquality::new();
            let mut problem = fixture.problem();
            let mut buf = [0.0; 256];
            let (p, con) = problem.split();
            let (mut vec, kkt) = carve_workspace(dims, &mut buf);
            con.conic_rhs(vec.bc);
            let mut kkt = Instrumented::new(kkt, Faults::NONE);
            let start = starting_point(p, &con, &mut vec, &mut kkt, &settings, Start::Cold);
            assert_eq!(start, Some(0));
            assert!(compute_scaling(
                &con, vec.s, vec.z, vec.w, vec.eta, vec.lambda
            ));
            let scaling = Scaling {
                w: &*vec.w,
                eta: &*vec.eta,
            };
            assert!(kkt.factor(p, &con, &scaling, &settings).is_some());
            let st = State {
                tau: 1.0,
                kappa: 1.0,
                norm_bc: 1.0,
                norm_q: 4.0,
                norm_p: 3.0,
            };
            let mm = Measures {
                r_tau: 0.0,
                mu: 1.0,
                pobj: 0.0,
                dobj: 0.0,
                pres: 0.0,
                dres: 0.0,
                pres_scale: 1.0,
                dres_scale: 1.0,
                qx: 0.0,
                bz: 0.0,
                norm_atz: 0.0,
                norm_ax_s: 0.0,
                norm_x: 0.0,
                norm_z: 0.0,
                norm_px: 0.0,
            };
            let (d_tau, d_kappa, alpha, sigma) =
                predictor_corrector(p, &con, &mut vec, &mut kkt, &settings, &st, &mm);
            assert!([d_tau, d_kappa, alpha, sigma].iter().all(|v| v.is_finite()));
            assert_eq!(
                kkt.solves_since_factor, 3,
                "full {full}, predictor {predictor}"
            );
            assert_eq!(
                kkt.budgets[..3],
                expected,
                "full {full}, predictor {predictor}"
            );
        }
    }
}

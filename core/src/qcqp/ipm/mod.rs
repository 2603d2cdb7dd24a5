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
//!
//! The parts: [`layout`] (the workspace carved into named vectors), [`termination`]
//! (residuals and the stopping tests), [`step`] (the Newton direction and the step length);
//! this module starts the iteration and runs it.

#[cfg(test)]
mod instrumented;
mod layout;
mod step;
mod termination;

#[cfg(feature = "active-set")]
use super::active_set;
use super::cones::{compute_scaling, Scaling};
#[cfg(feature = "active-set")]
use super::kkt::DenseKkt;
use super::kkt::KktSystem;
#[cfg(feature = "active-set")]
use super::linalg::fill;
use super::linalg::norm_inf;
#[cfg(feature = "polish")]
use super::polish;
use super::problem::Constraints;
use super::problem::ProblemRef;
use super::settings::Settings;
use super::status::DataError;
use super::status::{Info, Status};
#[cfg(feature = "active-set")]
use super::working_set;
use super::workspace::Workspace;
#[cfg(feature = "active-set")]
use layout::with_polish_scratch;
use layout::{carve_workspace, Vectors};
use nalgebra::RealField;
use step::{predictor_corrector, starting_point, step_limit};
#[cfg(feature = "active-set")]
use termination::meets_tolerances;
use termination::{
    converged, dual_infeasible, finish, measure, normalise_certificate, primal_infeasible,
    residual_quality, stop_early, unscale_all, State,
};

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

pub(super) fn c<T: RealField + Copy>(v: f64) -> T {
    nalgebra::convert(v)
}

/// Solves the problem with the dense KKT solver. The solution (or certificate) is left in the
/// workspace; `P` is restored (its strict lower triangle mirrors the upper one) on return.
///
/// A [`DataError`] names what is unusable before anything is computed: the problem's data
/// ([`ProblemRef::validate`]), a setting out of its range ([`Settings::check`]) or a workspace
/// of other dimensions.
pub fn solve<T: RealField + Copy>(
    problem: &mut ProblemRef<'_, T>,
    workspace: &mut Workspace<'_, T>,
    settings: &Settings<T>,
    start: Start,
) -> Result<Info<T>, DataError> {
    problem.validate()?;
    settings.check()?;
    if workspace.dims != problem.dims {
        return Err(DataError::Length {
            field: "workspace (dimensions differ from the problem's)",
            expected: problem.dims.workspace_len(),
        });
    }
    let d = problem.dims;
    let n = d.n;
    let (p, con) = problem.split();
    let (mut vectors, mut kkt) = carve_workspace(d, &mut *workspace.buf);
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
/// The active-set method before the iteration ([`Settings::active_set`]): from `x` in the
/// workspace for a warm start, zeros for a cold one. If it finds a point meeting the
/// `Solved` tolerances, leaves it in `vec` and returns its `Info`; otherwise `vec.x` and
/// `vec.z` are as they were (the iteration's start).
// Not inlined into `solve` (nor `iterate`): each keeps its own locals in its own frame, so the
// deepest chain of a solve (the iteration's KKT solves) does not carry the others' (measured on
// the firmware: `reports/firmware.md`'s peak stack).
#[inline(never)]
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
    let accept =
        |e: &working_set::KktError<T>| meets_tolerances(settings, None, e, bc_norm, q_norm);
    let (e, newton_steps) = with_polish_scratch(con.dims, vec, kkt, |x, z, s, sc| {
        let e = active_set::active_set_solve(p, con, settings, x, z, s, sc, accept);
        (e, sc.newton_steps)
    });
    let e = e?;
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
        newton_steps,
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
    let (after, bc_norm, q_norm, steps) = with_polish_scratch(con.dims, vec, kkt, |x, z, s, sc| {
        let before = working_set::kkt_error(p, con, sc.bc, x, z, sc.s, sc.err_x);
        let after = polish::polish(p, con, settings, x, z, s, before, sc);
        (after, norm_inf(sc.bc), norm_inf(con.q), sc.newton_steps)
    });
    info.newton_steps = steps;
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

#[inline(never)]
fn iterate<T: RealField + Copy, K: KktSystem<T>>(
    p: &mut [T],
    con: &Constraints<'_, T>,
    vec: &mut Vectors<'_, T>,
    kkt: &mut K,
    settings: &Settings<T>,
    start: Start,
) -> Info<T> {
    let d = con.dims;
    let (n, m) = (d.n, d.m());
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
    let Some(r) = starting_point(p, con, vec, kkt, settings, start) else {
        let mm = measure(p, con, vec, &st, nu);
        return finish(Status::NumericalError, 0, &mm, replaced, T::zero());
    };
    replaced += r;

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

        // α_aff and σ are read by `trace!` only (`--cfg qcqp_trace`).
        #[allow(unused_variables)]
        let (dt, dk, alpha_aff, sigma) =
            predictor_corrector(p_read, con, vec, kkt, settings, &st, &mm);
        {
            // A non-finite direction (a breakdown in the last digits, mostly in f32) must not
            // reach the iterate: stop at the current point instead. One NaN or infinity anywhere
            // is enough, so every entry is checked, not a norm of each part.
            let finite_direction = [dt, dk]
                .iter()
                .chain(vec.dx.iter())
                .chain(vec.dz.iter())
                .chain(vec.ds.iter())
                .all(|v| v.is_finite());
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::qcqp::dims::Dims;
    use crate::qcqp::problem::fixtures::BoxedEquality;
    use instrumented::{Faults, Instrumented};

    /// A setting out of range is an error naming it, before the workspace is touched.
    #[test]
    fn a_setting_out_of_range_is_a_data_error() {
        let mut fixture = BoxedEquality::new();
        let mut problem = fixture.problem();
        let mut buf = [7.0; 256];
        let mut ws = Workspace::from_buffer(BoxedEquality::DIMS, &mut buf).unwrap();
        let settings = Settings::default().with_step_fraction(1.0);
        assert_eq!(
            solve(&mut problem, &mut ws, &settings, Start::Cold),
            Err(DataError::Setting {
                field: "step_fraction",
                range: "in (0, 1)",
            })
        );
        assert!(ws.x().iter().all(|x| *x == 7.0));
        let settings = Settings::default().with_tolerance(f64::NAN);
        let err = solve(&mut problem, &mut ws, &settings, Start::Cold).unwrap_err();
        assert!(
            matches!(
                err,
                DataError::Setting {
                    field: "tol_primal_abs",
                    ..
                }
            ),
            "{err:?}"
        );
    }

    /// `iterate` from a cold start on [`BoxedEquality`] with `faults`: the result, the point
    /// `(x, z, s)` left in the workspace (`x` padded with zeros), and the factorisations and
    /// the pivots they replaced.
    fn iterate_faulty(
        settings: &Settings<f64>,
        faults: Faults,
    ) -> (Info<f64>, [[f64; 5]; 3], usize, usize) {
        let mut fixture = BoxedEquality::new();
        let mut problem = fixture.problem();
        let mut buf = [0.0; 256];
        let (p, con) = problem.split();
        let (mut vec, inner) = carve_workspace(BoxedEquality::DIMS, &mut buf);
        let mut kkt = Instrumented::new(inner, faults);
        let info = iterate(p, &con, &mut vec, &mut kkt, settings, Start::Cold);
        let mut point = [[0.0; 5]; 3];
        point[0][..2].copy_from_slice(vec.x);
        point[1].copy_from_slice(vec.z);
        point[2].copy_from_slice(vec.s);
        (info, point, kkt.factors, kkt.replaced)
    }

    /// The clean solve's iteration count, and the result and point of the same solve stopped
    /// one iteration earlier (which meets `reduced_tol`: `AlmostSolved`).
    fn one_iteration_early(settings: &Settings<f64>) -> (usize, Info<f64>, [[f64; 5]; 3]) {
        let (clean, _, _, _) = iterate_faulty(settings, Faults::NONE);
        assert_eq!(clean.status, Status::Solved);
        let last = clean.iterations;
        assert!(last >= 2, "{last} iterations");
        let (before, point, _, _) = iterate_faulty(&settings.with_max_iter(last - 1), Faults::NONE);
        assert_eq!(before.status, Status::AlmostSolved);
        (last, before, point)
    }

    /// The last iteration's corrector perturbed by `perturb` (its factorisation is number
    /// `last + 1`).
    fn perturb_last(last: usize, perturb: [f64; 2]) -> Faults {
        Faults {
            perturb_at: Some(last + 1..=last + 1),
            perturb,
            ..Faults::NONE
        }
    }

    /// A cold solve (no polish) of `min ½px² + qx` over `x ≥ lower` and the rows `g x ≤ h`
    /// (at most one): the result, `x` and the multipliers of the row (0 without one), the lower
    /// and the upper bound.
    fn solve_one_variable(
        p: f64,
        q: f64,
        g: &[f64],
        h: &[f64],
        lower: f64,
    ) -> (Info<f64>, [f64; 4]) {
        let dims = Dims {
            n: 1,
            n_eq: 0,
            n_ineq: g.len(),
            n_quad: 0,
            rank: 0,
        };
        let mut p = [p];
        let mut problem = ProblemRef {
            dims,
            p: &mut p,
            q: &[q],
            a: &[],
            b: &[],
            g,
            h,
            lower: &[lower],
            upper: &[f64::INFINITY],
            quad_l: &[],
            quad_q: &[],
            quad_r: &[],
        };
        let mut buffer = [0.0; 128];
        let mut ws = Workspace::from_buffer(dims, &mut buffer).unwrap();
        let settings = Settings::default().with_polish(false);
        let info = solve(&mut problem, &mut ws, &settings, Start::Cold).unwrap();
        let z_g = ws.ineq_multipliers().first().copied().unwrap_or(0.0);
        let values = [
            ws.x()[0],
            z_g,
            ws.lower_multipliers()[0],
            ws.upper_multipliers()[0],
        ];
        (info, values)
    }

    /// `x ≤ −1` (a row of `G`) and `x ≥ 0` (a bound) exclude each other: the certificate `z`
    /// (`A_cᵀz = 0`, `z ≥ 0`, `b_cᵀz < 0`) is returned scaled to `b_cᵀz = −1`, here 1 on both
    /// rows.
    #[test]
    fn a_primal_infeasibility_certificate_is_scaled_to_minus_one() {
        let (info, [_, row, bound, upper]) = solve_one_variable(1.0, 0.0, &[1.0], &[-1.0], 0.0);
        assert_eq!(info.status, Status::PrimalInfeasible);
        assert!((row - 1.0).abs() < 1e-9, "z_G {row}");
        assert!((bound - 1.0).abs() < 1e-9, "z_lower {bound}");
        assert_eq!(upper, 0.0);
    }

    /// A non-finite direction (NaN or an infinity in `Δx`, or in `Δz`) never reaches the
    /// iterate: the solve stops at the current point, `AlmostSolved` where that meets
    /// `reduced_tol`, the point a solve stopped one iteration earlier ends at.
    #[test]
    fn a_non_finite_direction_stops_the_solve_at_the_current_point() {
        let settings = Settings::<f64>::default();
        let (last, _, point_before) = one_iteration_early(&settings);
        let inf = f64::INFINITY;
        for perturb in [[f64::NAN, 0.0], [0.0, f64::NAN], [inf, 0.0], [0.0, -inf]] {
            let (info, point, _, _) = iterate_faulty(&settings, perturb_last(last, perturb));
            assert_eq!(info.status, Status::AlmostSolved, "{perturb:?}");
            assert_eq!(info.iterations, last - 1, "{perturb:?}");
            assert_eq!(point, point_before, "{perturb:?}");
        }
    }

    /// Three steps in a row of at most 1e-10 end the solve (`NumericalError` at a point short
    /// of the tolerances), and none before the third does: with every corrector direction
    /// from the first iteration on off by 1e12 per entry of `Δx`, the step limit of the bound
    /// it runs into is about 1e-12.
    #[test]
    fn three_tiny_steps_in_a_row_end_the_solve() {
        let settings = Settings::<f64>::default();
        let faults = Faults {
            perturb_at: Some(2..=usize::MAX),
            perturb: [1e12, 0.0],
            ..Faults::NONE
        };
        let (info, _, _, _) = iterate_faulty(&settings, faults);
        assert_eq!(info.status, Status::NumericalError);
        assert_eq!(info.iterations, 3);
    }

    /// `min −4x` over `x ≥ 0` is unbounded below: the certificate `x` (`P x = 0`, `A_c x` in
    /// the cones' recession directions, `qᵀx < 0`) is returned scaled to `qᵀx = −1`, here
    /// `x = 1/4`.
    #[test]
    fn a_dual_infeasibility_certificate_is_scaled_to_minus_one() {
        let (info, [x, ..]) = solve_one_variable(0.0, -4.0, &[], &[], 0.0);
        assert_eq!(info.status, Status::DualInfeasible);
        assert!((x - 0.25).abs() < 1e-9, "x {x}");
    }

    /// `Info::regularized_pivots` sums what every factorisation reports, the starting point's
    /// included: one factorisation for the start and one per iteration.
    #[test]
    fn every_factorisations_regularised_pivots_are_counted() {
        let settings = Settings::<f64>::default();
        let faults = Faults {
            extra: 1,
            ..Faults::NONE
        };
        let (info, _, factors, replaced) = iterate_faulty(&settings, faults);
        assert_eq!(info.status, Status::Solved);
        assert_eq!(factors, info.iterations + 1);
        assert_eq!(info.regularized_pivots, replaced + factors);
    }

    /// A step that makes a point meeting `reduced_tol` much worse is taken back: with the last
    /// step's direction off by 1e-2 (a breakdown of the last digits, here injected), the solve
    /// ends `AlmostSolved` at the point before that step, the point a solve stopped one
    /// iteration earlier ends at.
    #[test]
    fn a_step_that_makes_a_good_point_much_worse_is_taken_back() {
        let settings = Settings::<f64>::default();
        let (last, before, point_before) = one_iteration_early(&settings);
        let (info, point, _, _) = iterate_faulty(&settings, perturb_last(last, [-1e-2, 0.0]));
        assert_eq!(info.status, Status::AlmostSolved);
        assert_eq!(info.iterations, last - 1);
        for (a, b) in point.iter().flatten().zip(point_before.iter().flatten()) {
            assert!((a - b).abs() < 1e-12, "{point:?} vs {point_before:?}");
        }
        assert!((info.objective - before.objective).abs() < 1e-12);
        // µ = (sᵀz + τκ)/(ν + 1) at that point: τ and κ taken back too.
        assert!(
            (info.mu - before.mu).abs() < 1e-9 * before.mu,
            "mu {} vs {}",
            info.mu,
            before.mu
        );
    }

    /// A solve reads of the workspace only what its start asks for (`Start`): a buffer full
    /// of a previous solve's numbers, or of NaN, around the given `x` (and `z`) gives the
    /// result of a zeroed one bit for bit, for every start. (The NT scaling leaves the
    /// equality rows of `w` alone and only the cold start clears them; were they read, `1e3`
    /// there would move the refinement's residuals and NaN would end the solve.)
    #[test]
    fn a_solve_reads_only_the_start_it_is_given_from_the_workspace() {
        let solve_in = |fill: f64, start: Start| {
            let mut buffer = [fill; 256];
            let mut fixture = BoxedEquality::new();
            let mut problem = fixture.problem();
            let mut ws = Workspace::from_buffer(BoxedEquality::DIMS, &mut buffer).unwrap();
            ws.x_mut().copy_from_slice(&[0.1, 0.4]);
            ws.z_mut().copy_from_slice(&[0.5, 1.0, 1.0, 1.0, 1.0]);
            let info = solve(&mut problem, &mut ws, &Settings::default(), start).unwrap();
            let bits = |v: &[f64]| -> [u64; 8] {
                let mut out = [0; 8];
                for (o, x) in out.iter_mut().zip(v) {
                    *o = x.to_bits();
                }
                out
            };
            (
                info.status,
                info.iterations,
                info.objective.to_bits(),
                bits(ws.x()),
                bits(ws.z()),
            )
        };
        for start in [Start::Cold, Start::WarmPrimal, Start::WarmPrimalDual] {
            let clean = solve_in(0.0, start);
            assert_eq!(clean.0, Status::Solved, "{start:?}");
            assert!(clean.1 > 0, "{start:?}: the interior point iterated");
            for fill in [1e3, -7.0, f64::NAN] {
                assert_eq!(solve_in(fill, start), clean, "{start:?}, buffer of {fill}");
            }
        }
    }
}

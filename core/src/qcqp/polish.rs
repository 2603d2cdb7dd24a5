//! The polish of an interior-point solution (OSQP's idea, carried to QCQPs;
//! [`Settings::polish`]).
//!
//! The interior-point iterate is only `µ`-close to the solution. In f32 the iteration runs out
//! of digits near `µ ≈ 1e-4` (a second-order cone's scaling `W` is then too badly
//! conditioned, see `docs/paper-notes.md`), which leaves `x` 1e-3 off on some problems. By
//! then the iterate has found which constraints are active, and the solution is the root of
//! the KKT system with those constraints as equalities ([`super::working_set`]): no barrier,
//! no scaling, a system only as ill-conditioned as the problem itself.
//!
//! The guess: a constraint is active where its multiplier exceeds its slack. The result is kept
//! only if its multipliers have the right sign and its KKT error (constraint violation, dual
//! residual, complementarity) is no larger than the interior-point point's.

use super::linalg::{fill, norm_inf};
use super::problem::Constraints;
use super::settings::Settings;
use super::working_set::{settle, take_candidate, KktError, WorkingSetScratch, POLISH_STEPS};
use nalgebra::RealField;

/// Guesses the active set from the interior-point solution `(x, z, s)`: fills `fixed`,
/// `active` and `lam`.
fn guess_active_set<T: RealField + Copy>(
    con: &Constraints<'_, T>,
    z: &[T],
    s: &[T],
    sc: &mut WorkingSetScratch<'_, T>,
) {
    let d = con.dims;
    fill(sc.active, T::zero());
    for i in 0..d.n_ineq {
        let row = d.ineq_start() + i;
        if z[row] > s[row] {
            sc.active[row] = T::one();
        }
    }
    for j in 0..d.n {
        let (up, lo) = (d.upper_start() + j, d.lower_start() + j);
        let at_upper = con.has_upper(j) && z[up] > s[up];
        let at_lower = con.has_lower(j) && z[lo] > s[lo];
        sc.fixed[j] = match (at_upper, at_lower) {
            (true, true) if z[up] >= z[lo] => T::one(),
            (true, true) => -T::one(),
            (true, false) => T::one(),
            (false, true) => -T::one(),
            (false, false) => T::zero(),
        };
    }
    let sd = d.soc_dim();
    for i in 0..d.n_quad {
        let row = d.soc_start() + i * sd;
        let lambda = z[row] - z[row + sd - 1];
        // −g(x) = (s₀² − ‖s₁..‖²)/4 on the cone (see the module docs of `qcqp`).
        let mut slack = s[row] * s[row];
        for v in &s[row + 1..row + sd] {
            slack -= *v * *v;
        }
        slack *= nalgebra::convert(0.25);
        sc.lam[i] = lambda.max(T::zero());
        if lambda > slack {
            sc.active[row] = T::one();
        }
    }
}

/// Polishes `(x, z, s)` in place if that lowers the KKT error `before` (measured with
/// [`kkt_error`]). `p`'s strict lower triangle is used as scratch. Returns the new error,
/// or `None` if the point was kept.
#[allow(clippy::too_many_arguments)]
pub(crate) fn polish<T: RealField + Copy>(
    p: &mut [T],
    con: &Constraints<'_, T>,
    settings: &Settings<T>,
    x: &mut [T],
    z: &mut [T],
    s: &mut [T],
    before: KktError<T>,
    sc: &mut WorkingSetScratch<'_, T>,
) -> Option<KktError<T>> {
    guess_active_set(con, z, s, sc);
    let after = settle(p, con, settings, x, sc, true, POLISH_STEPS, |_| false)??;
    let (bc_norm, q_norm) = (norm_inf(sc.bc), norm_inf(con.q));
    let better = after.scaled(bc_norm, q_norm) <= before.scaled(bc_norm, q_norm);
    super::trace!("polish before {before:?} after {after:?}");
    if !(better && after.objective.is_finite()) {
        return None;
    }
    take_candidate(sc, x, z, s);
    Some(after)
}

//! The active-set method tried before the interior-point iteration
//! ([`Settings::active_set`]).
//!
//! It runs the working-set steps ([`super::working_set`]) from a primal point alone: the
//! working set starts empty (bar the bounds the point sits on) and grows by the most violated
//! constraint per step, dual active-set style, since the MPC's hierarchy constraints come in
//! nearly parallel runs along the horizon where adding every violated one at once
//! over-constrains. Its point is used only if it meets the interior point's own `Solved`
//! tolerances: a KKT point of a convex problem is its solution, so nothing is taken on trust.

use super::linalg::fill;
use super::problem::Constraints;
use super::settings::Settings;
use super::working_set::{settle, take_candidate, KktError, WorkingSetScratch, ACTIVE_SET_STEPS};
use nalgebra::RealField;

/// The working set the active-set method starts from: no inequality or cone, and each
/// variable fixed at a bound that `x` sits on or beyond (an elastic slack at 0, say: left
/// free with no curvature of its own, it would make the first system singular).
fn initial_working_set<T: RealField + Copy>(
    con: &Constraints<'_, T>,
    x: &[T],
    sc: &mut WorkingSetScratch<'_, T>,
) {
    fill(sc.active, T::zero());
    fill(sc.lam, T::zero());
    for j in 0..con.dims.n {
        sc.fixed[j] = if con.has_upper(j) && x[j] >= con.upper[j] {
            T::one()
        } else if con.has_lower(j) && x[j] <= con.lower[j] {
            -T::one()
        } else {
            T::zero()
        };
    }
}

/// The active-set method on its own (see [`Settings::active_set`]): from `x` and the
/// [`initial_working_set`], writes the settled point to `(x, z, s)` and returns its KKT
/// error if `accept` takes it; otherwise leaves `(x, z, s)` as they were. `sc.bc` must hold
/// `b_c`; `p`'s strict lower triangle is used as scratch.
#[allow(clippy::too_many_arguments)]
pub(crate) fn active_set_solve<T: RealField + Copy>(
    p: &mut [T],
    con: &Constraints<'_, T>,
    settings: &Settings<T>,
    x: &mut [T],
    z: &mut [T],
    s: &mut [T],
    sc: &mut WorkingSetScratch<'_, T>,
    accept: impl Fn(&KktError<T>) -> bool,
) -> Option<KktError<T>> {
    initial_working_set(con, x, sc);
    let after = settle(p, con, settings, x, sc, false, ACTIVE_SET_STEPS, &accept)??;
    super::trace!("active set: {after:?}");
    if !(after.objective.is_finite() && accept(&after)) {
        return None;
    }
    take_candidate(sc, x, z, s);
    Some(after)
}

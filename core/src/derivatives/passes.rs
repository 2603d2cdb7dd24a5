//! The derivative passes of the linearisation, dispatched to the model.
//!
//! By default these are the model's `_dq`/`_dqd` methods, which generated models implement as
//! unrolled lanes with the known zeros skipped. With the `compact-duals` feature (firmware,
//! sized for flash) they run the plain methods on [`Dual`] numbers instead: the unrolled lanes
//! are several times more code than calls to one out-of-line copy of each dual operation.
//! Both give the same numbers. With `compact-duals` each pass is also kept out of line: its
//! seeded dual inputs then live in its own frame, not all of them together in the caller's,
//! under the model's dual evaluation (the firmware's peak stack, `reports/firmware.md`).

use super::{constant_duals, position_duals};
use crate::model::{FrameKinematics, ModelError, RobotModel};
use crate::scalar::{Dual, Scalar};
use nalgebra::{SMatrix, SVector};

/// `b(q, q̇)` with `∂b/∂q̇` in the lanes.
#[cfg_attr(feature = "compact-duals", inline(never))]
#[cfg_attr(not(feature = "compact-duals"), inline)]
pub(crate) fn bias_dqd<M, S, const NQ: usize, const NA: usize, const NC: usize>(
    model: &M,
    q: &SVector<S, NQ>,
    qd: &SVector<S, NQ>,
    out: &mut SVector<Dual<S, NQ>, NQ>,
) where
    M: RobotModel<NQ, NA, NC>,
    S: Scalar,
{
    if cfg!(feature = "compact-duals") {
        // `ID(q, q̇, 0) = b(q, q̇)` bit for bit (the q̈ terms add exact zeros; tested below), so
        // one dual copy of the inverse dynamics serves both passes: 11 KB less flash.
        let rest = SVector::from_element(Dual::constant(S::zero()));
        model.inverse_dynamics(&constant_duals(q), &position_duals(qd), &rest, out);
    } else {
        model.bias_dqd(q, qd, out);
    }
}

/// `ID(q, q̇, q̈)` with `∂ID/∂q` in the lanes.
#[cfg_attr(feature = "compact-duals", inline(never))]
#[cfg_attr(not(feature = "compact-duals"), inline)]
pub(crate) fn inverse_dynamics_dq<M, S, const NQ: usize, const NA: usize, const NC: usize>(
    model: &M,
    q: &SVector<S, NQ>,
    qd: &SVector<S, NQ>,
    qdd: &SVector<S, NQ>,
    out: &mut SVector<Dual<S, NQ>, NQ>,
) where
    M: RobotModel<NQ, NA, NC>,
    S: Scalar,
{
    if cfg!(feature = "compact-duals") {
        model.inverse_dynamics(
            &position_duals(q),
            &constant_duals(qd),
            &constant_duals(qdd),
            out,
        );
    } else {
        model.inverse_dynamics_dq(q, qd, qdd, out);
    }
}

/// `J_c(q)` with `∂J_c/∂q` in the lanes.
#[cfg_attr(feature = "compact-duals", inline(never))]
#[cfg_attr(not(feature = "compact-duals"), inline)]
pub(crate) fn constraint_jacobian_dq<M, S, const NQ: usize, const NA: usize, const NC: usize>(
    model: &M,
    q: &SVector<S, NQ>,
    out: &mut SMatrix<Dual<S, NQ>, NC, NQ>,
) where
    M: RobotModel<NQ, NA, NC>,
    S: Scalar,
{
    if cfg!(feature = "compact-duals") {
        model.constraint_jacobian(&position_duals(q), out);
    } else {
        model.constraint_jacobian_dq(q, out);
    }
}

/// `J̇_c q̇` with its `q` partials in the lanes.
#[cfg_attr(feature = "compact-duals", inline(never))]
#[cfg_attr(not(feature = "compact-duals"), inline)]
pub(crate) fn constraint_bias_dq<M, S, const NQ: usize, const NA: usize, const NC: usize>(
    model: &M,
    q: &SVector<S, NQ>,
    qd: &SVector<S, NQ>,
    out: &mut SVector<Dual<S, NQ>, NC>,
) where
    M: RobotModel<NQ, NA, NC>,
    S: Scalar,
{
    if cfg!(feature = "compact-duals") {
        model.constraint_bias(&position_duals(q), &constant_duals(qd), out);
    } else {
        model.constraint_bias_dq(q, qd, out);
    }
}

/// A task frame's kinematics with their `q` partials in the lanes.
#[cfg_attr(feature = "compact-duals", inline(never))]
#[cfg_attr(not(feature = "compact-duals"), inline)]
pub(crate) fn frame_kinematics_dq<M, S, const NQ: usize, const NA: usize, const NC: usize>(
    model: &M,
    frame: usize,
    q: &SVector<S, NQ>,
    qd: &SVector<S, NQ>,
    out: &mut FrameKinematics<Dual<S, NQ>, NQ>,
) -> Result<(), ModelError>
where
    M: RobotModel<NQ, NA, NC>,
    S: Scalar,
{
    if cfg!(feature = "compact-duals") {
        model.frame_kinematics(frame, &position_duals(q), &constant_duals(qd), out)
    } else {
        model.frame_kinematics_dq(frame, q, qd, out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::{Scorpio, ScorpioReduced};

    /// A deterministic state away from every special angle.
    fn state<const N: usize>(seed: f64) -> (SVector<f64, N>, SVector<f64, N>, SVector<f64, N>) {
        let f = |k: usize, a: f64| (seed * 1.7 + k as f64 * a).sin() * 1.3;
        (
            SVector::from_fn(|k, _| f(k, 0.9)),
            SVector::from_fn(|k, _| f(k, 2.3) * 2.0),
            SVector::from_fn(|k, _| f(k, 3.1) * 5.0),
        )
    }

    /// Values and lanes equal (`==`: the lanes skip only operations on exact zeros).
    fn same<const N: usize>(a: &[Dual<f64, N>], b: &[Dual<f64, N>]) {
        for (x, y) in a.iter().zip(b) {
            assert_eq!(x.value, y.value);
            assert_eq!(x.deriv, y.deriv);
        }
    }

    fn check<M: RobotModel<N, NA, NC>, const N: usize, const NA: usize, const NC: usize>(
        model: &M,
    ) {
        let zero = Dual::constant(0.0);
        for seed in 0..5 {
            let (q, qd, qdd) = state::<N>(f64::from(seed));
            let (qc, qdc) = (constant_duals(&q), constant_duals(&qd));
            let (qs, qds) = (position_duals(&q), position_duals(&qd));
            let (mut a, mut b) = (SVector::from_element(zero), SVector::from_element(zero));
            model.bias_dqd(&q, &qd, &mut a);
            model.bias(&qc, &qds, &mut b);
            same(a.as_slice(), b.as_slice());
            // The compact-duals bias pass: the inverse dynamics at rest.
            model.inverse_dynamics(&qc, &qds, &SVector::from_element(zero), &mut b);
            same(a.as_slice(), b.as_slice());
            model.inverse_dynamics_dq(&q, &qd, &qdd, &mut a);
            model.inverse_dynamics(&qs, &qdc, &constant_duals(&qdd), &mut b);
            same(a.as_slice(), b.as_slice());
            let (mut a, mut b) = (SMatrix::from_element(zero), SMatrix::from_element(zero));
            model.constraint_jacobian_dq(&q, &mut a);
            model.constraint_jacobian(&qs, &mut b);
            same(a.as_slice(), b.as_slice());
            let (mut a, mut b) = (SVector::from_element(zero), SVector::from_element(zero));
            model.constraint_bias_dq(&q, &qd, &mut a);
            model.constraint_bias(&qs, &qdc, &mut b);
            same(a.as_slice(), b.as_slice());
            for frame in 0..M::TASK_FRAMES.len() {
                let (mut a, mut b) = (FrameKinematics::zeros(), FrameKinematics::zeros());
                assert!(model.frame_kinematics_dq(frame, &q, &qd, &mut a).is_ok());
                assert!(model.frame_kinematics(frame, &qs, &qdc, &mut b).is_ok());
                same(a.position.as_slice(), b.position.as_slice());
                same(a.jacobian.as_slice(), b.jacobian.as_slice());
                same(a.bias.as_slice(), b.bias.as_slice());
            }
        }
    }

    #[test]
    fn generated_lanes_equal_the_dual_passes() {
        check(&ScorpioReduced);
        check(&Scorpio);
    }
}

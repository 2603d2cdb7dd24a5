//! Task-row kinematics with their state derivatives, and the task weight.
//!
//! Only `q` is seeded (`NQ` dual lanes, not `2 NQ`): the `q̇` derivatives follow in closed form
//! from what the `q` pass gives. With `J = ∂p/∂q`, the velocity `J q̇` has `∂/∂q̇ = J`, and
//! `J̇ q̇ = Σ_jk ∂²p/∂q_j∂q_k q̇_j q̇_k` is a quadratic form in `q̇`, so
//! `∂(J̇ q̇)/∂q̇ = 2 ∂(J q̇)/∂q` (the Hessian is symmetric).

use super::{LinearisationError, TaskRow, TaskWeight};
use crate::derivatives::{passes, DynamicsWorkspace};
use crate::model::{FrameKinematics, RobotModel};
use crate::real::{lit, Real};
use crate::scalar::Dual;
use nalgebra::{SMatrix, SVector};

/// Every task row's kinematics at one state, with their derivatives in `q` (at fixed `q̇`, `q̈`).
pub(super) struct RowKinematics<T, const NT: usize, const NQ: usize> {
    /// Task position `p`.
    pub position: SVector<T, NT>,
    /// `∂p/∂q`, from the dual pass.
    pub position_dq: SMatrix<T, NT, NQ>,
    /// The model's Jacobian `J` (equal to `∂p/∂q`).
    pub jacobian: SMatrix<T, NT, NQ>,
    /// Task velocity `J q̇`.
    pub velocity: SVector<T, NT>,
    /// `∂(J q̇)/∂q`; half of `∂(J̇ q̇)/∂q̇`.
    pub velocity_dq: SMatrix<T, NT, NQ>,
    /// Task acceleration `J q̈ + J̇ q̇` at the given `q̈`.
    pub acceleration: SVector<T, NT>,
    /// `∂(J q̈ + J̇ q̇)/∂q` at fixed `q̈`, `q̇`.
    pub acceleration_dq: SMatrix<T, NT, NQ>,
}

/// Kinematics of every task row at `(q, q̇)`, acceleration at `q̈` (one frame evaluation per
/// run of rows on the same frame).
pub(super) fn row_kinematics<
    Model,
    T,
    const NQ: usize,
    const NA: usize,
    const NC: usize,
    const NT: usize,
>(
    model: &Model,
    tasks: &[TaskRow<T>; NT],
    q: &SVector<T, NQ>,
    qd: &SVector<T, NQ>,
    qdd: &SVector<T, NQ>,
) -> Result<RowKinematics<T, NT, NQ>, LinearisationError>
where
    Model: RobotModel<NQ, NA, NC>,
    T: Real,
{
    let mut out = RowKinematics {
        position: SVector::zeros(),
        position_dq: SMatrix::zeros(),
        jacobian: SMatrix::zeros(),
        velocity: SVector::zeros(),
        velocity_dq: SMatrix::zeros(),
        acceleration: SVector::zeros(),
        acceleration_dq: SMatrix::zeros(),
    };
    let mut kin = FrameKinematics::<Dual<T, NQ>, NQ>::zeros();
    let mut loaded: Option<usize> = None;
    for (r, row) in tasks.iter().enumerate() {
        if row.axis > 2 {
            return Err(LinearisationError::BadTaskAxis);
        }
        if loaded != Some(row.frame) {
            passes::frame_kinematics_dq(model, row.frame, q, qd, &mut kin)?;
            loaded = Some(row.frame);
        }
        let position = kin.position[row.axis];
        let bias = kin.bias[row.axis];
        out.position[r] = position.value;
        let mut velocity = lit::<T>(0.0);
        let mut acceleration = bias.value;
        for j in 0..NQ {
            let jj = kin.jacobian[(row.axis, j)].value;
            out.jacobian[(r, j)] = jj;
            velocity += jj * qd[j];
            acceleration += jj * qdd[j];
        }
        out.velocity[r] = velocity;
        out.acceleration[r] = acceleration;
        for k in 0..NQ {
            let mut velocity_dq = lit::<T>(0.0);
            let mut acceleration_dq = bias.deriv[k];
            for j in 0..NQ {
                let djj = kin.jacobian[(row.axis, j)].deriv[k];
                velocity_dq += djj * qd[j];
                acceleration_dq += djj * qdd[j];
            }
            out.position_dq[(r, k)] = position.deriv[k];
            out.velocity_dq[(r, k)] = velocity_dq;
            out.acceleration_dq[(r, k)] = acceleration_dq;
        }
    }
    Ok(out)
}

/// `Λ = (J M⁻¹ N_cᵀ Jᵀ + μI)⁻¹` for the stacked task rows, or the diagonal of the task weights. `ws`
/// must hold `M(q)`'s factor and `J_c(q)` (only read for [`TaskWeight::TaskInertia`]).
pub(super) fn task_weight<T: Real, const NQ: usize, const NC: usize, const NT: usize>(
    weight: &TaskWeight<T>,
    tasks: &[TaskRow<T>; NT],
    jacobian: &SMatrix<T, NT, NQ>,
    ws: &DynamicsWorkspace<T, NQ, NC>,
    out: &mut SMatrix<T, NT, NT>,
) -> Result<(), LinearisationError> {
    match weight {
        TaskWeight::PerTask => {
            out.fill(lit(0.0));
            for (r, row) in tasks.iter().enumerate() {
                out[(r, r)] = row.weight;
            }
            Ok(())
        }
        TaskWeight::TaskInertia { regularisation } => {
            let jc = &ws.constraint_jacobian;
            let mut minv_jt = jacobian.transpose(); // NQ × NT
            let mut minv_jct = jc.transpose(); // NQ × NC
            if !(ws.solve_mass_mut(&mut minv_jt) && ws.solve_mass_mut(&mut minv_jct)) {
                return Err(LinearisationError::SingularMassMatrix);
            }
            let mut lambda_c_inv = SMatrix::<T, NC, NC>::zeros();
            lambda_c_inv.gemm(lit(1.0), jc, &minv_jct, lit(0.0));
            let lambda_c_chol = lambda_c_inv
                .cholesky()
                .ok_or(LinearisationError::SingularTaskInertia)?;
            let mut jc_minv_jt = SMatrix::<T, NC, NT>::zeros();
            jc_minv_jt.gemm(lit(1.0), jc, &minv_jt, lit(0.0));
            let corr = lambda_c_chol.solve(&jc_minv_jt); // NC × NT
            let mut inv = SMatrix::<T, NT, NT>::zeros();
            inv.gemm(lit(1.0), jacobian, &minv_jt, lit(0.0));
            inv.gemm_tr(lit(-1.0), &jc_minv_jt, &corr, lit(1.0));
            for r in 0..NT {
                inv[(r, r)] += *regularisation;
            }
            let half = lit::<T>(0.5);
            for r in 0..NT {
                for c in (r + 1)..NT {
                    let v = half * (inv[(r, c)] + inv[(c, r)]);
                    inv[(r, c)] = v;
                    inv[(c, r)] = v;
                }
            }
            let chol = inv
                .cholesky()
                .ok_or(LinearisationError::SingularTaskInertia)?;
            *out = chol.inverse();
            Ok(())
        }
    }
}

//! Forward dynamics of the tree and their exact partial derivatives.
//!
//! `q̈ = M(q)⁻¹ (τ − J_c(q)ᵀ F_c − b(q, q̇))`, with the constraint force `F_c` an input (zero for
//! the plain tree). Differentiating `M q̈ + b + J_cᵀ F_c = τ` at fixed `τ`, `F_c` gives
//!
//! - `∂q̈/∂q = −M⁻¹ (∂ID(q, q̇, q̈)/∂q + ∂(J_cᵀ F_c)/∂q)` at the current `q̈`,
//! - `∂q̈/∂q̇ = −M⁻¹ ∂b/∂q̇`,
//!
//! where `ID(q, q̇, q̈) = M q̈ + b` is the generated inverse dynamics. Both partials come from
//! one forward-mode [`Dual`] pass each, with one derivative direction per joint, through the
//! generated code: exact to rounding, no finite differences. (Generated models unroll those
//! passes lane by lane and skip the lanes known to be zero; see [`RobotModel::bias_dqd`].)
//!
//! ```
//! use hmpc_core::derivatives::{forward_dynamics_derivatives, DynamicsWorkspace, ForwardDynamicsDerivatives};
//! use hmpc_core::models::ScorpioReduced;
//! use nalgebra::SVector;
//!
//! let q = SVector::<f64, 8>::from(ScorpioReduced::PAPER_INITIAL);
//! let zero8 = SVector::<f64, 8>::zeros();
//! let mut ws = DynamicsWorkspace::new();
//! let mut out = ForwardDynamicsDerivatives::new();
//! forward_dynamics_derivatives(&ScorpioReduced, &q, &zero8, &zero8, &SVector::zeros(), &mut ws, &mut out)
//!     .expect("Scorpio's mass matrix is positive definite");
//! assert!(out.qdd.iter().all(|a| a.is_finite()));
//! ```

pub(crate) mod passes;

use crate::model::RobotModel;
use crate::scalar::{Dual, Scalar};
use nalgebra::{Cholesky, RealField, SMatrix, SVector};

/// Why forward dynamics could not be computed (no NaN is ever returned instead).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum DynamicsError {
    /// An input (`q`, `q̇`, `τ` or `F_c`) held a NaN or an infinity.
    NonFiniteInput,
    /// The mass matrix is not (numerically) positive definite: its Cholesky factorisation
    /// failed or a pivot fell below `ε · max diag(M)`.
    MassNotPositiveDefinite,
    /// The result overflowed (the mass matrix is nearly singular).
    NonFiniteResult,
}

/// Caller-owned buffers of the forward dynamics. After a successful call, `mass`, `bias` and
/// `constraint_jacobian` hold `M(q)`, `b(q, q̇)` and `J_c(q)` at the evaluated state, so callers
/// that also need them (the MPC linearisation) need not evaluate them again.
#[derive(Clone, Debug)]
pub struct DynamicsWorkspace<T: Scalar, const NQ: usize, const NC: usize> {
    /// `M(q)`.
    pub mass: SMatrix<T, NQ, NQ>,
    /// `b(q, q̇)`.
    pub bias: SVector<T, NQ>,
    /// `J_c(q)`.
    pub constraint_jacobian: SMatrix<T, NC, NQ>,
    /// `q̈` of the last evaluation.
    pub qdd: SVector<T, NQ>,
    /// Lower Cholesky factor `L` of `M` (valid when `factored`).
    factor: SMatrix<T, NQ, NQ>,
    /// `1 / L_kk` (the solves multiply instead of dividing).
    inverse_diagonal: SVector<T, NQ>,
    factored: bool,
    tau_dual: SVector<Dual<T, NQ>, NQ>,
    jacobian_dual: SMatrix<Dual<T, NQ>, NC, NQ>,
}

impl<T: RealField + Scalar + Copy, const NQ: usize, const NC: usize> Default
    for DynamicsWorkspace<T, NQ, NC>
{
    fn default() -> Self {
        Self::new()
    }
}

impl<T: RealField + Scalar + Copy, const NQ: usize, const NC: usize> DynamicsWorkspace<T, NQ, NC> {
    /// Zeroed buffers.
    pub fn new() -> Self {
        let zero = <T as Scalar>::zero();
        let dual_zero = Dual::<T, NQ>::constant(zero);
        Self {
            mass: SMatrix::from_element(zero),
            bias: SVector::from_element(zero),
            constraint_jacobian: SMatrix::from_element(zero),
            qdd: SVector::from_element(zero),
            factor: SMatrix::from_element(zero),
            inverse_diagonal: SVector::from_element(zero),
            factored: false,
            tau_dual: SVector::from_element(dual_zero),
            jacobian_dual: SMatrix::from_element(dual_zero),
        }
    }

    /// Solves `M x = rhs` in place with the factorisation of the last successful call
    /// (returns `false`, leaving `rhs` unchanged, if there is none).
    pub fn solve_mass_mut<const K: usize>(&self, rhs: &mut SMatrix<T, NQ, K>) -> bool {
        if !self.factored {
            return false;
        }
        let l = &self.factor;
        let inverse_diagonal = &self.inverse_diagonal;
        for c in 0..K {
            // L y = rhs, then Lᵀ x = y.
            for i in 0..NQ {
                let mut v = rhs[(i, c)];
                for k in 0..i {
                    v -= l[(i, k)] * rhs[(k, c)];
                }
                rhs[(i, c)] = v * inverse_diagonal[i];
            }
            for i in (0..NQ).rev() {
                let mut v = rhs[(i, c)];
                for k in i + 1..NQ {
                    v -= l[(k, i)] * rhs[(k, c)];
                }
                rhs[(i, c)] = v * inverse_diagonal[i];
            }
        }
        true
    }
}

impl<T: RealField + Scalar + Copy, const NQ: usize, const NC: usize> DynamicsWorkspace<T, NQ, NC> {
    /// `J_c(q)` with `∂J_c/∂q_k` in derivative lane `k`, from the last successful
    /// [`forward_dynamics_derivatives`] (it is evaluated there anyway; the MPC linearisation
    /// reuses it for the loop-closure rows).
    pub fn constraint_jacobian_partials(&self) -> &SMatrix<Dual<T, NQ>, NC, NQ> {
        &self.jacobian_dual
    }

    /// Evaluates `M(q)` and `J_c(q)` and factorises `M` (no dynamics): what a caller needs for
    /// [`Self::solve_mass_mut`] at a state where no forward dynamics are wanted.
    pub fn load_mass<M, const NA: usize>(
        &mut self,
        model: &M,
        q: &SVector<T, NQ>,
    ) -> Result<(), DynamicsError>
    where
        M: RobotModel<NQ, NA, NC>,
    {
        if !all_finite(q) {
            return Err(DynamicsError::NonFiniteInput);
        }
        model.mass_matrix(q, &mut self.mass);
        model.constraint_jacobian(q, &mut self.constraint_jacobian);
        factor_mass(self)
    }
}

/// `q` as duals seeded with one derivative direction per joint (lane `k` is `∂/∂q_k`): all a
/// function of `q` alone needs, and, with `q̇` held constant, the `q` half of a state derivative.
pub fn position_duals<T: Scalar, const NQ: usize>(q: &SVector<T, NQ>) -> SVector<Dual<T, NQ>, NQ> {
    let mut out = SVector::<Dual<T, NQ>, NQ>::from_element(Dual::constant(T::zero()));
    for k in 0..NQ {
        out[k] = Dual::variable(q[k], k);
    }
    out
}

/// `v` as constant duals (all derivative lanes zero).
pub fn constant_duals<T: Scalar, const NQ: usize, const N: usize>(
    v: &SVector<T, NQ>,
) -> SVector<Dual<T, N>, NQ> {
    v.map(Dual::constant)
}

/// Forward dynamics and their partial derivatives (row `i` is `q̈_i`).
#[derive(Clone, Debug, PartialEq)]
pub struct ForwardDynamicsDerivatives<T: Scalar, const NQ: usize> {
    /// `q̈`.
    pub qdd: SVector<T, NQ>,
    /// `∂q̈/∂q`.
    pub dqdd_dq: SMatrix<T, NQ, NQ>,
    /// `∂q̈/∂q̇`.
    pub dqdd_dqd: SMatrix<T, NQ, NQ>,
}

impl<T: RealField + Scalar + Copy, const NQ: usize> Default for ForwardDynamicsDerivatives<T, NQ> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: RealField + Scalar + Copy, const NQ: usize> ForwardDynamicsDerivatives<T, NQ> {
    /// All zeros.
    pub fn new() -> Self {
        let zero = <T as Scalar>::zero();
        Self {
            qdd: SVector::from_element(zero),
            dqdd_dq: SMatrix::from_element(zero),
            dqdd_dqd: SMatrix::from_element(zero),
        }
    }
}

fn all_finite<T: Scalar, const R: usize, const C: usize>(m: &SMatrix<T, R, C>) -> bool {
    // Over the storage slice: nalgebra's strided `iter` is several times slower here.
    m.as_slice().iter().all(|v| v.real().is_finite())
}

/// Factorises `M` into the workspace, rejecting matrices that are not safely definite.
fn factor_mass<T: RealField + Scalar + Copy, const NQ: usize, const NC: usize>(
    ws: &mut DynamicsWorkspace<T, NQ, NC>,
) -> Result<(), DynamicsError> {
    ws.factored = false;
    let largest = ws
        .mass
        .diagonal()
        .iter()
        .fold(<T as Scalar>::zero(), |m, &d| if d > m { d } else { m });
    let chol = Cholesky::new(ws.mass).ok_or(DynamicsError::MassNotPositiveDefinite)?;
    let floor = T::default_epsilon() * largest;
    ws.factor = chol.unpack();
    if (0..NQ).any(|k| {
        let p = ws.factor[(k, k)];
        p * p <= floor
    }) {
        return Err(DynamicsError::MassNotPositiveDefinite);
    }
    for k in 0..NQ {
        ws.inverse_diagonal[k] = <T as Scalar>::one() / ws.factor[(k, k)];
    }
    ws.factored = true;
    Ok(())
}

/// Tree forward dynamics `q̈ = M⁻¹(τ − J_cᵀ F_c − b)`, into `ws.qdd` (also fills `ws.mass`,
/// `ws.bias`, `ws.constraint_jacobian`).
pub fn forward_dynamics<M, T, const NQ: usize, const NA: usize, const NC: usize>(
    model: &M,
    q: &SVector<T, NQ>,
    qd: &SVector<T, NQ>,
    tau: &SVector<T, NQ>,
    constraint_force: &SVector<T, NC>,
    ws: &mut DynamicsWorkspace<T, NQ, NC>,
) -> Result<(), DynamicsError>
where
    M: RobotModel<NQ, NA, NC>,
    T: RealField + Scalar + Copy,
{
    if !(all_finite(q) && all_finite(qd) && all_finite(tau) && all_finite(constraint_force)) {
        return Err(DynamicsError::NonFiniteInput);
    }
    model.mass_matrix(q, &mut ws.mass);
    model.bias(q, qd, &mut ws.bias);
    model.constraint_jacobian(q, &mut ws.constraint_jacobian);
    solve_accelerations(tau, constraint_force, ws)
}

/// Factorises `ws.mass` and solves `M q̈ = τ − b − J_cᵀ F_c` into `ws.qdd` (`ws` holds `M`, `b`
/// and `J_c` at the state).
fn solve_accelerations<T: RealField + Scalar + Copy, const NQ: usize, const NC: usize>(
    tau: &SVector<T, NQ>,
    constraint_force: &SVector<T, NC>,
    ws: &mut DynamicsWorkspace<T, NQ, NC>,
) -> Result<(), DynamicsError> {
    factor_mass(ws)?;
    // rhs = τ − b − J_cᵀ F_c, solved in place.
    ws.qdd.copy_from(tau);
    ws.qdd -= &ws.bias;
    ws.qdd.gemv_tr(
        -<T as Scalar>::one(),
        &ws.constraint_jacobian,
        constraint_force,
        <T as Scalar>::one(),
    );
    let mut qdd = ws.qdd;
    if !ws.solve_mass_mut(&mut qdd) {
        return Err(DynamicsError::MassNotPositiveDefinite);
    }
    if !all_finite(&qdd) {
        return Err(DynamicsError::NonFiniteResult);
    }
    ws.qdd = qdd;
    Ok(())
}

/// Forward dynamics and their exact partials `∂q̈/∂q`, `∂q̈/∂q̇` (see the module docs).
///
/// Cost: the mass matrix and its factorisation, one dual pass (NQ directions) through the
/// inverse dynamics and the constraint Jacobian, one through the bias (these two also give `b`
/// and `J_c`), and `2 NQ` triangular solves. `ws` afterwards holds what [`forward_dynamics`]
/// leaves there, with the same values.
pub fn forward_dynamics_derivatives<M, T, const NQ: usize, const NA: usize, const NC: usize>(
    model: &M,
    q: &SVector<T, NQ>,
    qd: &SVector<T, NQ>,
    tau: &SVector<T, NQ>,
    constraint_force: &SVector<T, NC>,
    ws: &mut DynamicsWorkspace<T, NQ, NC>,
    out: &mut ForwardDynamicsDerivatives<T, NQ>,
) -> Result<(), DynamicsError>
where
    M: RobotModel<NQ, NA, NC>,
    T: RealField + Scalar + Copy,
{
    if !(all_finite(q) && all_finite(qd) && all_finite(tau) && all_finite(constraint_force)) {
        return Err(DynamicsError::NonFiniteInput);
    }
    // The passes that do not need q̈ go first: the value part of a dual evaluation is the plain
    // one, operation for operation, so they also give `b(q, q̇)` and `J_c(q)` (the same numbers
    // as `forward_dynamics`, without evaluating those functions twice).
    // ∂b/∂q̇, q̇ seeded.
    passes::bias_dqd(model, q, qd, &mut ws.tau_dual);
    for i in 0..NQ {
        ws.bias[i] = ws.tau_dual[i].value;
        for k in 0..NQ {
            out.dqdd_dqd[(i, k)] = -ws.tau_dual[i].deriv[k];
        }
    }
    // J_c(q) with its q partials.
    passes::constraint_jacobian_dq(model, q, &mut ws.jacobian_dual);
    for r in 0..NC {
        for j in 0..NQ {
            ws.constraint_jacobian[(r, j)] = ws.jacobian_dual[(r, j)].value;
        }
    }
    model.mass_matrix(q, &mut ws.mass);
    solve_accelerations(tau, constraint_force, ws)?;
    out.qdd.copy_from(&ws.qdd);

    // ∂/∂q of ID(q, q̇, q̈) + J_c(q)ᵀ F_c at the q̈ just found, q seeded along every joint.
    let qdd = ws.qdd;
    passes::inverse_dynamics_dq(model, q, qd, &qdd, &mut ws.tau_dual);
    for i in 0..NQ {
        let mut row = ws.tau_dual[i];
        for r in 0..NC {
            row += ws.jacobian_dual[(r, i)] * Dual::constant(constraint_force[r]);
        }
        for k in 0..NQ {
            out.dqdd_dq[(i, k)] = -row.deriv[k];
        }
    }

    if !(ws.solve_mass_mut(&mut out.dqdd_dq) && ws.solve_mass_mut(&mut out.dqdd_dqd)) {
        return Err(DynamicsError::MassNotPositiveDefinite);
    }
    if !(all_finite(&out.dqdd_dq) && all_finite(&out.dqdd_dqd)) {
        return Err(DynamicsError::NonFiniteResult);
    }
    Ok(())
}

//! Constrained dynamics of a tree with loop closures, paper (1)–(5).
//!
//! The equations of motion are `M q̈ + b + J_cᵀ F_c = Uᵀ Γ` together with the acceleration-level
//! closure `J_c q̈ + J̇_c q̇ = 0`. Eliminating `F_c` gives
//!
//! * `Λ_c = (J_c M⁻¹ J_cᵀ)⁻¹`, `J̄_c = M⁻¹ J_cᵀ Λ_c` (dynamically consistent inverse),
//! * `N_c = I − J̄_c J_c` (constraint null-space projector, `N_c M⁻¹ = M⁻¹ N_cᵀ`),
//! * `F_c = J̄_cᵀ (Uᵀ Γ − b) + Λ_c J̇_c q̇` — the paper's (3) with the sign of the `J̇_c q̇` term
//!   as it follows from (2) (see `docs/paper-notes.md`),
//! * `M q̈ + b_c = N_cᵀ Uᵀ Γ` with `b_c = N_cᵀ b + J_cᵀ Λ_c J̇_c q̇` (4).
//!
//! Because `M⁻¹ N_cᵀ = N_c M⁻¹ =: G` (the constrained inverse inertia), the forward dynamics are
//! affine in the torque: `q̈ = G Uᵀ Γ + q̈₀`, `q̈₀ = −M⁻¹ b_c = −G b − J̄_c J̇_c q̇`.
//!
//! [`ConstrainedDynamics`] is the caller-owned workspace: [`ConstrainedDynamics::update`]
//! evaluates the model at a state and fills every buffer; the other methods are then cheap.
//! `M` and `J_c M⁻¹ J_cᵀ` are factorised by Cholesky with a relative pivot tolerance, so a
//! rank-deficient constraint Jacobian is reported as
//! [`ConstrainedError::ConstraintRankDeficient`] instead of producing NaN; an optional damping
//! `μ` (`Λ_c = (J_c M⁻¹ J_cᵀ + μ I)⁻¹`) trades exactness for robustness near singularities.

use crate::model::{ModelError, RobotModel};
use crate::real::{all_finite, is_nonnegative, lit, Real};
use crate::spd::{cholesky_in_place, cholesky_inverse, default_tolerance, FactorError};
use nalgebra::{SMatrix, SVector};

/// Numerical settings of [`ConstrainedDynamics::update`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConstrainedSettings<T> {
    /// Relative pivot tolerance of the Cholesky factorisations of `M` and `J_c M⁻¹ J_cᵀ`.
    pub relative_tolerance: T,
    /// Damping `μ ≥ 0` added to the diagonal of `J_c M⁻¹ J_cᵀ`. `0` (default) is exact.
    pub constraint_damping: T,
}

impl<T: Real> Default for ConstrainedSettings<T> {
    fn default() -> Self {
        Self {
            relative_tolerance: default_tolerance(),
            constraint_damping: lit(0.0),
        }
    }
}

/// Why the constrained dynamics could not be evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ConstrainedError {
    /// The model rejected the query.
    Model(ModelError),
    /// `q`, `q̇` or `Γ` held a NaN or an infinity.
    NonFiniteInput,
    /// The model returned a non-finite `M`, `b`, `J_c` or `J̇_c q̇`.
    NonFiniteModelOutput,
    /// `M` is not numerically positive definite.
    MassMatrixNotPositiveDefinite(FactorError),
    /// `J_c M⁻¹ J_cᵀ` is singular: the constraint rows are (numerically) dependent.
    ConstraintRankDeficient(FactorError),
    /// An entry of the model's `ACTUATED` list is not a joint index.
    BadActuatedIndex {
        /// Position in `ACTUATED`.
        entry: usize,
    },
    /// The settings hold a negative or non-finite value.
    BadSettings,
}

impl From<ModelError> for ConstrainedError {
    fn from(e: ModelError) -> Self {
        Self::Model(e)
    }
}

/// Workspace and results of the constrained dynamics at one state `(q, q̇)`.
///
/// All fields are valid after a successful [`update`](Self::update); their names say which
/// quantity of the paper they hold.
#[derive(Clone, Debug)]
pub struct ConstrainedDynamics<T: Real, const NQ: usize, const NA: usize, const NC: usize> {
    /// `M(q)`.
    pub mass: SMatrix<T, NQ, NQ>,
    /// `M⁻¹`.
    pub mass_inverse: SMatrix<T, NQ, NQ>,
    /// `b(q, q̇)`: Coriolis/centrifugal plus gravity.
    pub bias: SVector<T, NQ>,
    /// `J_c(q)`.
    pub constraint_jacobian: SMatrix<T, NC, NQ>,
    /// `J̇_c q̇`.
    pub constraint_bias: SVector<T, NC>,
    /// `M⁻¹ J_cᵀ`.
    pub mass_inverse_jct: SMatrix<T, NQ, NC>,
    /// `Λ_c = (J_c M⁻¹ J_cᵀ)⁻¹`.
    pub constraint_inertia: SMatrix<T, NC, NC>,
    /// `J̄_c = M⁻¹ J_cᵀ Λ_c`.
    pub jc_bar: SMatrix<T, NQ, NC>,
    /// `N_c = I − J̄_c J_c`.
    pub null_space: SMatrix<T, NQ, NQ>,
    /// `G = N_c M⁻¹ = M⁻¹ N_cᵀ` (symmetric positive semidefinite).
    pub constrained_inverse_inertia: SMatrix<T, NQ, NQ>,
    /// `b_c = N_cᵀ b + J_cᵀ Λ_c J̇_c q̇`.
    pub constrained_bias: SVector<T, NQ>,
    /// `q̈₀ = −M⁻¹ b_c`: the constrained acceleration at `Γ = 0`.
    pub drift_acceleration: SVector<T, NQ>,
    /// `F_c` at `Γ = 0`: `−J̄_cᵀ b + Λ_c J̇_c q̇`.
    pub drift_constraint_force: SVector<T, NC>,
    /// Joint index of each actuated joint (the selection `U`).
    pub actuated: [usize; NA],
    jc_mass_inverse: SMatrix<T, NC, NQ>,
    factor_nq: SMatrix<T, NQ, NQ>,
    factor_nc: SMatrix<T, NC, NC>,
    lambda_jdot: SVector<T, NC>,
}

impl<T: Real, const NQ: usize, const NA: usize, const NC: usize> Default
    for ConstrainedDynamics<T, NQ, NA, NC>
{
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real, const NQ: usize, const NA: usize, const NC: usize>
    ConstrainedDynamics<T, NQ, NA, NC>
{
    /// A zeroed workspace.
    pub fn new() -> Self {
        let z = lit::<T>(0.0);
        Self {
            mass: SMatrix::from_element(z),
            mass_inverse: SMatrix::from_element(z),
            bias: SVector::from_element(z),
            constraint_jacobian: SMatrix::from_element(z),
            constraint_bias: SVector::from_element(z),
            mass_inverse_jct: SMatrix::from_element(z),
            constraint_inertia: SMatrix::from_element(z),
            jc_bar: SMatrix::from_element(z),
            null_space: SMatrix::from_element(z),
            constrained_inverse_inertia: SMatrix::from_element(z),
            constrained_bias: SVector::from_element(z),
            drift_acceleration: SVector::from_element(z),
            drift_constraint_force: SVector::from_element(z),
            actuated: [0; NA],
            jc_mass_inverse: SMatrix::from_element(z),
            factor_nq: SMatrix::from_element(z),
            factor_nc: SMatrix::from_element(z),
            lambda_jdot: SVector::from_element(z),
        }
    }

    /// Evaluates the model at `(q, q̇)` and computes every quantity of (1)–(5).
    pub fn update<R: RobotModel<NQ, NA, NC>>(
        &mut self,
        model: &R,
        q: &SVector<T, NQ>,
        qd: &SVector<T, NQ>,
        settings: &ConstrainedSettings<T>,
    ) -> Result<(), ConstrainedError> {
        if !all_finite(q) || !all_finite(qd) {
            return Err(ConstrainedError::NonFiniteInput);
        }
        let zero = lit::<T>(0.0);
        let one = lit::<T>(1.0);
        if !is_nonnegative(settings.constraint_damping)
            || !is_nonnegative(settings.relative_tolerance)
        {
            return Err(ConstrainedError::BadSettings);
        }
        for (entry, &joint) in R::ACTUATED.iter().enumerate() {
            if joint >= NQ {
                return Err(ConstrainedError::BadActuatedIndex { entry });
            }
        }
        self.actuated = R::ACTUATED;
        model.mass_matrix(q, &mut self.mass);
        model.bias(q, qd, &mut self.bias);
        model.constraint_jacobian(q, &mut self.constraint_jacobian);
        model.constraint_bias(q, qd, &mut self.constraint_bias);
        if !all_finite(&self.mass)
            || !all_finite(&self.bias)
            || !all_finite(&self.constraint_jacobian)
            || !all_finite(&self.constraint_bias)
        {
            return Err(ConstrainedError::NonFiniteModelOutput);
        }

        self.factor_nq.copy_from(&self.mass);
        cholesky_in_place(&mut self.factor_nq, settings.relative_tolerance)
            .map_err(ConstrainedError::MassMatrixNotPositiveDefinite)?;
        cholesky_inverse(&self.factor_nq, &mut self.mass_inverse);

        let jc = &self.constraint_jacobian;
        // J_c M⁻¹ (M⁻¹ is symmetric), then its transpose M⁻¹ J_cᵀ.
        self.jc_mass_inverse.gemm(one, jc, &self.mass_inverse, zero);
        self.jc_mass_inverse
            .transpose_to(&mut self.mass_inverse_jct);
        self.factor_nc.gemm(one, jc, &self.mass_inverse_jct, zero);
        for i in 0..NC {
            self.factor_nc[(i, i)] += settings.constraint_damping;
        }
        cholesky_in_place(&mut self.factor_nc, settings.relative_tolerance)
            .map_err(ConstrainedError::ConstraintRankDeficient)?;
        cholesky_inverse(&self.factor_nc, &mut self.constraint_inertia);

        self.jc_bar
            .gemm(one, &self.mass_inverse_jct, &self.constraint_inertia, zero);
        self.null_space.fill_with_identity();
        self.null_space.gemm(-one, &self.jc_bar, jc, one);
        self.constrained_inverse_inertia
            .copy_from(&self.mass_inverse);
        self.constrained_inverse_inertia
            .gemm(-one, &self.jc_bar, &self.jc_mass_inverse, one);

        self.lambda_jdot
            .gemv(one, &self.constraint_inertia, &self.constraint_bias, zero);
        self.constrained_bias
            .gemv_tr(one, &self.null_space, &self.bias, zero);
        self.constrained_bias
            .gemv_tr(one, jc, &self.lambda_jdot, one);
        self.drift_constraint_force
            .gemv_tr(-one, &self.jc_bar, &self.bias, zero);
        self.drift_constraint_force += self.lambda_jdot;
        self.drift_acceleration
            .gemv(-one, &self.constrained_inverse_inertia, &self.bias, zero);
        self.drift_acceleration
            .gemv(-one, &self.jc_bar, &self.constraint_bias, one);
        Ok(())
    }

    /// `τ = Uᵀ Γ`: spreads actuator torques onto the joints.
    pub fn actuated_torque(&self, gamma: &SVector<T, NA>, tau: &mut SVector<T, NQ>) {
        tau.fill(lit(0.0));
        for (k, &joint) in self.actuated.iter().enumerate() {
            if let (Some(t), Some(g)) = (tau.get_mut(joint), gamma.get(k)) {
                *t += *g;
            }
        }
    }

    /// The constraint force (3): `F_c = J̄_cᵀ (Uᵀ Γ − b) + Λ_c J̇_c q̇`.
    pub fn constraint_force(&self, gamma: &SVector<T, NA>, force: &mut SVector<T, NC>) {
        force.copy_from(&self.drift_constraint_force);
        for (k, &joint) in self.actuated.iter().enumerate() {
            if let Some(g) = gamma.get(k) {
                for c in 0..NC {
                    if let Some(j) = self.jc_bar.get((joint, c)) {
                        force[c] += *j * *g;
                    }
                }
            }
        }
    }

    /// Constrained forward dynamics: `q̈ = M⁻¹ (Uᵀ Γ − b − J_cᵀ F_c)` with `F_c` from (3),
    /// computed as `q̈ = G Uᵀ Γ + q̈₀`. Also returns `F_c`.
    pub fn forward_dynamics(
        &self,
        gamma: &SVector<T, NA>,
        qdd: &mut SVector<T, NQ>,
        force: &mut SVector<T, NC>,
    ) -> Result<(), ConstrainedError> {
        if !all_finite(gamma) {
            return Err(ConstrainedError::NonFiniteInput);
        }
        qdd.copy_from(&self.drift_acceleration);
        for (k, &joint) in self.actuated.iter().enumerate() {
            if let Some(g) = gamma.get(k) {
                for i in 0..NQ {
                    if let Some(gi) = self.constrained_inverse_inertia.get((i, joint)) {
                        qdd[i] += *gi * *g;
                    }
                }
            }
        }
        self.constraint_force(gamma, force);
        Ok(())
    }
}

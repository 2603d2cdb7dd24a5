//! Hierarchical whole-body control for constrained, underactuated robots, paper (6)–(12).
//!
//! With the constrained dynamics of [`crate::constrained`], the acceleration of task `k` is
//! affine in the actuator torque:
//!
//! `ẍ_k = 𝓜_k Γ + a_k`, `𝓜_k = J_k N_c M⁻¹ Uᵀ = J_k G Uᵀ`, `a_k = J_k q̈₀ + J̇_k q̇`
//!
//! (the paper's (5); its `b = ẍ^d − a_k`). The single-task WBC (9) is the minimum-norm solution
//! of `𝓜 Γ = b` in the metric `Φ⁻¹ = U G Uᵀ` of (8):
//! `Γ = Φ 𝓜ᵀ (𝓜 Φ 𝓜ᵀ)⁻¹ b`, with `Λ_{1|UN_c} = (𝓜 Φ 𝓜ᵀ)⁻¹` the task inertia of (7).
//!
//! Several tasks are handled lexicographically in torque space (Sentis 2010), which is the
//! paper's (10) with the two corrections of `docs/paper-notes.md` ("Hierarchical WBC"): every
//! task uses `b_c`, and each lower task only sees what the higher ones left, after their
//! acceleration is subtracted:
//!
//! ```text
//! Γ ← 0, Z ← I
//! for k = 1..n_t:   𝓜̃ = 𝓜_k Z,   Γ ← Γ + Φ 𝓜̃ᵀ (𝓜̃ Φ 𝓜̃ᵀ)⁻¹ (ẍ_k^cmd − a_k − 𝓜_k Γ),
//!                   Z ← Z − Φ 𝓜̃ᵀ (𝓜̃ Φ 𝓜̃ᵀ)⁻¹ 𝓜̃
//! ```
//!
//! `Z` is the `Φ⁻¹`-orthogonal null-space projector of the tasks above, so `𝓜_j Z = 0` for
//! `j < k`: a lower task's torque leaves every higher task's acceleration unchanged (12).
//! For one task, or a fully actuated unconstrained robot, this reduces to (9) and to classical
//! operational-space control (`Φ = M`, `Γ = J_1ᵀ Λ_1 (ẍ^d − J̇q̇ + J M⁻¹ b) + …`).
//!
//! [`single_task_optimal`] solves the optimisation form (8) through its KKT system instead of
//! the closed form; the tests check that both agree.

use crate::constrained::{ConstrainedDynamics, ConstrainedError, ConstrainedSettings};
use crate::model::{FrameKinematics, ModelError, RobotModel};
use crate::real::{all_finite, is_nonnegative, is_positive, lit, Real};
use crate::spd::{cholesky_in_place, cholesky_solve_in_place, default_tolerance, FactorError};
use crate::task::{TaskReference, TaskSet, MAX_TASK_DIM};
use nalgebra::{SMatrix, SVector};

const D: usize = MAX_TASK_DIM;

/// Settings of the WBC.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WbcSettings<T> {
    /// Settings of the constrained dynamics.
    pub constrained: ConstrainedSettings<T>,
    /// Relative pivot tolerance for `Φ⁻¹` and the task Gram matrices `𝓜̃ Φ 𝓜̃ᵀ`.
    pub relative_tolerance: T,
    /// Damping `λ ≥ 0` added to the highest-priority task's Gram matrix diagonal, relative to
    /// its largest diagonal entry (`0`, the default, is exact).
    pub top_task_damping: T,
    /// The same for every lower-priority task (default `1e-2`). A small value keeps a task that
    /// conflicts with the ones above (or nears a singularity) from demanding unbounded torque,
    /// at the cost of exactness for that task only: the higher tasks' accelerations are
    /// untouched by it. On the paper scenario the undamped WBC (`≤ 1e-3`) drives Scorpio into
    /// a torque blow-up near `t = 0.65 s`; `3e-3 … 1e-1` all complete (see README).
    pub lower_task_damping: T,
    /// Joint damping `K_d ≥ 0` (1/s) in what the tasks leave free: after the last task, the
    /// torque in the tasks' null space that brings `q̈` closest to `−K_d q̇` (least squares,
    /// damped like a lower task). The minimum-norm torque of the tasks leaves a redundant
    /// robot's self-motion to gravity; this damps it (on the Panda's scenario, 7 joints and 5
    /// task rows, the WBC's accumulated error 2.64 → 2.44). `0` (the default): off.
    pub joint_damping: T,
}

impl<T: Real> WbcSettings<T> {
    /// No damping at all: the exact hierarchical WBC (10)–(12).
    pub fn exact() -> Self {
        Self {
            lower_task_damping: lit(0.0),
            ..Self::default()
        }
    }
}

impl<T: Real> Default for WbcSettings<T> {
    fn default() -> Self {
        Self {
            constrained: ConstrainedSettings::default(),
            relative_tolerance: default_tolerance(),
            top_task_damping: lit(0.0),
            lower_task_damping: lit(1e-2),
            joint_damping: lit(0.0),
        }
    }
}

/// Why the WBC could not compute a torque.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum WbcError {
    /// The constrained dynamics failed.
    Constrained(ConstrainedError),
    /// A task-frame query failed.
    Model(ModelError),
    /// `Φ⁻¹ = U N_c M⁻¹ Uᵀ` is singular: the actuators cannot move the constrained robot in
    /// every direction (the paper's condition `ŪN_c U N_c = N_c` fails).
    NotControllable(FactorError),
    /// Task `task` (priority index) has a singular Gram matrix `𝓜̃ Φ 𝓜̃ᵀ` (task singular or in
    /// conflict with the tasks above) and no damping was set.
    TaskSingular {
        /// Priority index of the task.
        task: usize,
        /// Factorisation failure.
        error: FactorError,
    },
    /// Fewer references than tasks.
    MissingReference {
        /// Priority index of the first task without a reference.
        task: usize,
    },
    /// A reference or the result held a NaN or an infinity.
    NonFinite,
    /// Negative or non-finite settings.
    BadSettings,
    /// The KKT system of the optimisation form (8) is singular (`𝓜` without full row rank).
    SingularKkt,
}

impl From<ConstrainedError> for WbcError {
    fn from(e: ConstrainedError) -> Self {
        Self::Constrained(e)
    }
}

impl From<ModelError> for WbcError {
    fn from(e: ModelError) -> Self {
        Self::Model(e)
    }
}

/// Per-task quantities of the last WBC evaluation, in selected coordinates (rows past the
/// task's dimension are zero).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaskTerms<T: Real, const NQ: usize, const NA: usize> {
    /// Task position `x_k = f_k(q)`.
    pub position: SVector<T, D>,
    /// Task velocity `J_k q̇`.
    pub velocity: SVector<T, D>,
    /// Task Jacobian `J_k`.
    pub jacobian: SMatrix<T, D, NQ>,
    /// `J̇_k q̇`.
    pub jacobian_bias: SVector<T, D>,
    /// `𝓜_k = J_k N_c M⁻¹ Uᵀ`: task acceleration per unit actuator torque.
    pub actuation: SMatrix<T, D, NA>,
    /// `a_k = J_k q̈₀ + J̇_k q̇`: task acceleration at zero torque.
    pub drift: SVector<T, D>,
    /// Commanded acceleration `ẍ^d + K_p (x^d − x) + K_v (ẋ^d − ẋ)` (16).
    pub commanded_acceleration: SVector<T, D>,
    /// Position error `x^d − x`.
    pub error: SVector<T, D>,
}

impl<T: Real, const NQ: usize, const NA: usize> TaskTerms<T, NQ, NA> {
    fn zeros() -> Self {
        let z = lit::<T>(0.0);
        Self {
            position: SVector::from_element(z),
            velocity: SVector::from_element(z),
            jacobian: SMatrix::from_element(z),
            jacobian_bias: SVector::from_element(z),
            actuation: SMatrix::from_element(z),
            drift: SVector::from_element(z),
            commanded_acceleration: SVector::from_element(z),
            error: SVector::from_element(z),
        }
    }
}

/// The WBC workspace and its last result. Caller-owned; no allocation.
#[derive(Clone, Debug)]
pub struct Wbc<T: Real, const NQ: usize, const NA: usize, const NC: usize, const NT: usize> {
    /// Constrained dynamics at the last state.
    pub dynamics: ConstrainedDynamics<T, NQ, NA, NC>,
    /// Per-task terms, by priority index (only the first `tasks.len()` are valid).
    pub terms: [TaskTerms<T, NQ, NA>; NT],
    /// `Φ⁻¹ = U G Uᵀ` (actuated-space inverse inertia of the constrained robot).
    pub weight: SMatrix<T, NA, NA>,
    /// The torque command `Γ`.
    pub gamma: SVector<T, NA>,
    /// Constraint force `F_c` the torque produces (3).
    pub constraint_force: SVector<T, NC>,
    /// Joint acceleration `q̈` the torque produces.
    pub acceleration: SVector<T, NQ>,
    /// The projector `Z` left after the last task.
    pub projector: SMatrix<T, NA, NA>,
    /// `|Γ_j| ≤ torque_limit[j]`: the torque is clamped to it before it is returned (and the
    /// acceleration and constraint force are those of the clamped torque). Infinite (the
    /// default): no limit.
    pub torque_limit: SVector<T, NA>,
    weight_factor: SMatrix<T, NA, NA>,
    kinematics: FrameKinematics<T, NQ>,
    jg: SMatrix<T, D, NQ>,
    projected: SMatrix<T, D, NA>,
    solved: SMatrix<T, D, NA>,
    weighted: SMatrix<T, NA, D>,
    gram: SMatrix<T, D, D>,
    rhs: SVector<T, D>,
    null_actuation: SMatrix<T, NQ, NA>,
    null_gram: SMatrix<T, NA, NA>,
    null_rhs: SVector<T, NA>,
    null_error: SVector<T, NQ>,
}

impl<T: Real, const NQ: usize, const NA: usize, const NC: usize, const NT: usize> Default
    for Wbc<T, NQ, NA, NC, NT>
{
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real, const NQ: usize, const NA: usize, const NC: usize, const NT: usize>
    Wbc<T, NQ, NA, NC, NT>
{
    /// A zeroed workspace.
    pub fn new() -> Self {
        let z = lit::<T>(0.0);
        Self {
            dynamics: ConstrainedDynamics::new(),
            terms: [TaskTerms::zeros(); NT],
            weight: SMatrix::from_element(z),
            gamma: SVector::from_element(z),
            constraint_force: SVector::from_element(z),
            acceleration: SVector::from_element(z),
            projector: SMatrix::from_element(z),
            torque_limit: SVector::from_element(lit::<T>(1.0) / z),
            weight_factor: SMatrix::from_element(z),
            kinematics: FrameKinematics::zeros(),
            jg: SMatrix::from_element(z),
            projected: SMatrix::from_element(z),
            solved: SMatrix::from_element(z),
            weighted: SMatrix::from_element(z),
            gram: SMatrix::from_element(z),
            rhs: SVector::from_element(z),
            null_actuation: SMatrix::from_element(z),
            null_gram: SMatrix::from_element(z),
            null_rhs: SVector::from_element(z),
            null_error: SVector::from_element(z),
        }
    }

    /// One WBC step at `(q, q̇)`: updates the constrained dynamics, then computes `Γ`
    /// ([`Self::gamma`]) for `tasks` tracking `references[k]` (one per task, same order).
    pub fn compute<R: RobotModel<NQ, NA, NC>>(
        &mut self,
        model: &R,
        tasks: &TaskSet<T, NT>,
        references: &[TaskReference<T>],
        q: &SVector<T, NQ>,
        qd: &SVector<T, NQ>,
        settings: &WbcSettings<T>,
    ) -> Result<&SVector<T, NA>, WbcError> {
        self.dynamics.update(model, q, qd, &settings.constrained)?;
        self.compute_with_dynamics(model, tasks, references, q, qd, settings)
    }

    /// Like [`Self::compute`], but reuses [`Self::dynamics`] as already updated at `(q, q̇)`.
    pub fn compute_with_dynamics<R: RobotModel<NQ, NA, NC>>(
        &mut self,
        model: &R,
        tasks: &TaskSet<T, NT>,
        references: &[TaskReference<T>],
        q: &SVector<T, NQ>,
        qd: &SVector<T, NQ>,
        settings: &WbcSettings<T>,
    ) -> Result<&SVector<T, NA>, WbcError> {
        let (zero, one) = (lit::<T>(0.0), lit::<T>(1.0));
        if !is_nonnegative(settings.top_task_damping)
            || !is_nonnegative(settings.lower_task_damping)
            || !is_nonnegative(settings.relative_tolerance)
            || !is_nonnegative(settings.joint_damping)
            || !crate::real::is_finite(settings.joint_damping)
        {
            return Err(WbcError::BadSettings);
        }
        if references.len() < tasks.len() {
            return Err(WbcError::MissingReference {
                task: references.len(),
            });
        }
        self.build_weight();
        self.weight_factor.copy_from(&self.weight);
        cholesky_in_place(&mut self.weight_factor, settings.relative_tolerance)
            .map_err(WbcError::NotControllable)?;
        self.gamma.fill(zero);
        self.projector.fill_with_identity();

        for (k, (task, reference)) in tasks.tasks().iter().zip(references.iter()).enumerate() {
            let Some(terms) = self.terms.get_mut(k) else {
                break;
            };
            if !all_finite(&reference.position)
                || !all_finite(&reference.velocity)
                || !all_finite(&reference.acceleration)
            {
                return Err(WbcError::NonFinite);
            }
            model.frame_kinematics(task.frame, q, qd, &mut self.kinematics)?;
            task.select_kinematics(
                &self.kinematics,
                &mut terms.position,
                &mut terms.jacobian,
                &mut terms.jacobian_bias,
            );
            let dim = task.dim();
            // 𝓜_k = J_k G Uᵀ (columns of J_k G at the actuated joints).
            self.jg.gemm(
                one,
                &terms.jacobian,
                &self.dynamics.constrained_inverse_inertia,
                zero,
            );
            for (a, &joint) in self.dynamics.actuated.iter().enumerate() {
                for r in 0..D {
                    terms.actuation[(r, a)] = self.jg.get((r, joint)).copied().unwrap_or(zero);
                }
            }
            terms.velocity.gemv(one, &terms.jacobian, qd, zero);
            terms.drift.gemv(
                one,
                &terms.jacobian,
                &self.dynamics.drift_acceleration,
                zero,
            );
            terms.drift += terms.jacobian_bias;
            for r in 0..D {
                if r < dim {
                    terms.error[r] = reference.position[r] - terms.position[r];
                    terms.commanded_acceleration[r] = reference.acceleration[r]
                        + task.kp[r] * terms.error[r]
                        + task.kv[r] * (reference.velocity[r] - terms.velocity[r]);
                } else {
                    terms.error[r] = zero;
                    terms.commanded_acceleration[r] = zero;
                }
            }

            // 𝓜̃ = 𝓜_k Z, and Φ 𝓜̃ᵀ by a Cholesky solve with Φ⁻¹.
            self.projected
                .gemm(one, &terms.actuation, &self.projector, zero);
            self.projected.transpose_to(&mut self.weighted);
            cholesky_solve_in_place(&self.weight_factor, &mut self.weighted);
            self.gram.gemm(one, &self.projected, &self.weighted, zero);
            let mut scale = zero;
            for r in 0..dim.min(D) {
                if self.gram[(r, r)] > scale {
                    scale = self.gram[(r, r)];
                }
            }
            if !is_positive(scale) {
                return Err(WbcError::TaskSingular {
                    task: k,
                    error: FactorError::NotPositiveDefinite { index: 0 },
                });
            }
            let damping = if k == 0 {
                settings.top_task_damping
            } else {
                settings.lower_task_damping
            };
            for r in 0..D {
                if r < dim {
                    self.gram[(r, r)] += damping * scale;
                } else {
                    // Unused rows: decoupled identity, zero right-hand side.
                    self.gram[(r, r)] = scale;
                }
            }
            cholesky_in_place(&mut self.gram, settings.relative_tolerance)
                .map_err(|error| WbcError::TaskSingular { task: k, error })?;

            // Γ ← Γ + Φ 𝓜̃ᵀ S⁻¹ (ẍ^cmd − a_k − 𝓜_k Γ): higher-priority acceleration compensated.
            self.rhs.copy_from(&terms.commanded_acceleration);
            self.rhs -= terms.drift;
            self.rhs.gemv(-one, &terms.actuation, &self.gamma, one);
            for r in dim..D {
                self.rhs[r] = zero;
            }
            cholesky_solve_in_place(&self.gram, &mut self.rhs);
            self.gamma.gemv(one, &self.weighted, &self.rhs, one);

            // Z ← Z − Φ 𝓜̃ᵀ S⁻¹ 𝓜̃.
            self.solved.copy_from(&self.projected);
            cholesky_solve_in_place(&self.gram, &mut self.solved);
            self.projector.gemm(-one, &self.weighted, &self.solved, one);
        }
        if is_positive(settings.joint_damping) {
            self.damp_self_motion(qd, settings)?;
        }
        if !all_finite(&self.gamma) {
            return Err(WbcError::NonFinite);
        }
        crate::safety::saturate(&mut self.gamma, &self.torque_limit);
        self.dynamics.forward_dynamics(
            &self.gamma,
            &mut self.acceleration,
            &mut self.constraint_force,
        )?;
        Ok(&self.gamma)
    }

    /// The null-space step of [`WbcSettings::joint_damping`]: with `A = G Uᵀ Z` (the joint
    /// accelerations of torques the tasks do not see), `Γ ← Γ + Z τ` where
    /// `(AᵀA + λ s I) τ = Aᵀ (−K_d q̇ − q̈(Γ))`, `s` the largest diagonal entry of `AᵀA`.
    fn damp_self_motion(
        &mut self,
        qd: &SVector<T, NQ>,
        settings: &WbcSettings<T>,
    ) -> Result<(), WbcError> {
        let (zero, one) = (lit::<T>(0.0), lit::<T>(1.0));
        let g = &self.dynamics.constrained_inverse_inertia;
        // q̈(Γ) = q̈₀ + G Uᵀ Γ; the residual to the damping target.
        self.null_error.copy_from(&self.dynamics.drift_acceleration);
        for (a, &joint) in self.dynamics.actuated.iter().enumerate() {
            self.null_error.axpy(self.gamma[a], &g.column(joint), one);
        }
        self.null_error.axpy(-settings.joint_damping, qd, -one);
        // A = (G Uᵀ) Z.
        for a in 0..NA {
            let mut column = self.null_actuation.column_mut(a);
            column.fill(zero);
            for (b, &joint) in self.dynamics.actuated.iter().enumerate() {
                column.axpy(self.projector[(b, a)], &g.column(joint), one);
            }
        }
        self.null_gram
            .gemm_tr(one, &self.null_actuation, &self.null_actuation, zero);
        let mut scale = zero;
        for a in 0..NA {
            if self.null_gram[(a, a)] > scale {
                scale = self.null_gram[(a, a)];
            }
        }
        if !is_positive(scale) {
            return Ok(()); // the tasks leave no freedom
        }
        // `AᵀA` is singular (rank = the free directions); a direction it misses has `Z τ = 0`
        // (`G Uᵀ` has full column rank), so any positive damping only keeps the factor defined.
        let damping = if is_positive(settings.lower_task_damping) {
            settings.lower_task_damping
        } else {
            lit(1e-9)
        };
        for a in 0..NA {
            self.null_gram[(a, a)] += damping * scale;
        }
        cholesky_in_place(&mut self.null_gram, settings.relative_tolerance)
            .map_err(WbcError::NotControllable)?;
        self.null_rhs
            .gemv_tr(one, &self.null_actuation, &self.null_error, zero);
        cholesky_solve_in_place(&self.null_gram, &mut self.null_rhs);
        self.gamma.gemv(one, &self.projector, &self.null_rhs, one);
        Ok(())
    }

    /// `Φ⁻¹ = U G Uᵀ`: rows and columns of `G` at the actuated joints.
    fn build_weight(&mut self) {
        let zero = lit::<T>(0.0);
        let g = &self.dynamics.constrained_inverse_inertia;
        for (a, &ja) in self.dynamics.actuated.iter().enumerate() {
            for (b, &jb) in self.dynamics.actuated.iter().enumerate() {
                self.weight[(a, b)] = g.get((ja, jb)).copied().unwrap_or(zero);
            }
        }
    }
}

/// The optimisation form (8) of the single-task WBC, solved through its KKT system:
/// `min Γᵀ Φ⁻¹ Γ` s.t. `𝓜 Γ = b`, i.e. `[Φ⁻¹ 𝓜ᵀ; 𝓜 0] [Γ; ν] = [0; b]`.
///
/// `weight` is `Φ⁻¹`, `actuation` is `𝓜` (`R × NA`, full row rank), `b` the task-acceleration
/// target minus the drift. `K` must equal `NA + R` (checked at compile time). When `𝓜` has full
/// row rank the minimisers of (6) are exactly the feasible points of (8), so this is the paper's
/// (6)–(9) chain solved as an optimisation problem rather than by the closed form (9).
pub fn single_task_optimal<T: Real, const NA: usize, const R: usize, const K: usize>(
    weight: &SMatrix<T, NA, NA>,
    actuation: &SMatrix<T, R, NA>,
    b: &SVector<T, R>,
) -> Result<SVector<T, NA>, WbcError>
where
    // nalgebra's LU of a K × K matrix (true of every concrete K).
    nalgebra::Const<K>: nalgebra::DimMin<nalgebra::Const<K>, Output = nalgebra::Const<K>>,
{
    const { assert!(K == NA + R, "K must equal NA + R") };
    let zero = lit::<T>(0.0);
    let mut kkt = SMatrix::<T, K, K>::from_element(zero);
    kkt.fixed_view_mut::<NA, NA>(0, 0).copy_from(weight);
    kkt.fixed_view_mut::<R, NA>(NA, 0).copy_from(actuation);
    kkt.fixed_view_mut::<NA, R>(0, NA).tr_copy_from(actuation);
    let mut rhs = SVector::<T, K>::from_element(zero);
    rhs.fixed_rows_mut::<R>(NA).copy_from(b);
    // The KKT matrix is symmetric indefinite by design: LU with partial pivoting.
    if !kkt.lu().solve_mut(&mut rhs) {
        return Err(WbcError::SingularKkt);
    }
    let mut gamma = SVector::<T, NA>::from_element(zero);
    for a in 0..NA {
        gamma[a] = rhs[a];
    }
    if !all_finite(&gamma) {
        return Err(WbcError::NonFinite);
    }
    Ok(gamma)
}

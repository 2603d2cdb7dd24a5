//! The robot model interface: what a (generated) model provides to every algorithm.
//!
//! A model is constant data plus straight-line code; it holds no buffers. The dimensions are
//! const parameters so that every algorithm above it is sized at compile time:
//! `NQ` tree joints (revolute or prismatic), `NA` actuated joints, `NC` holonomic constraint
//! rows (loop closures, then mimic joints).
//!
//! All kinematic quantities are expressed in the base frame (gravity along its −z), except the
//! loop-closure residual, whose rows are expressed in the body frame the side file names.

use crate::derivatives::{constant_duals, position_duals};
use crate::scalar::{Dual, Scalar};
use nalgebra::{SMatrix, SVector, Vector3};

/// Errors a model query can return instead of panicking.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ModelError {
    /// A task-frame index at or past [`RobotModel::TASK_FRAMES`]`.len()`.
    UnknownFrame,
    /// An input held a NaN or an infinity.
    NonFiniteInput,
}

/// Position, Jacobian and velocity-product term of one task frame's origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameKinematics<S: Scalar, const NQ: usize> {
    /// Origin position in the base frame, metres.
    pub position: Vector3<S>,
    /// Linear-velocity Jacobian `∂position/∂q` (3 × NQ).
    pub jacobian: SMatrix<S, 3, NQ>,
    /// `J̇ q̇`: the task acceleration at `q̈ = 0`.
    pub bias: Vector3<S>,
}

impl<S: Scalar, const NQ: usize> FrameKinematics<S, NQ> {
    /// All-zero kinematics, for initialising workspaces.
    pub fn zeros() -> Self {
        Self {
            position: Vector3::from_element(S::zero()),
            jacobian: SMatrix::from_element(S::zero()),
            bias: Vector3::from_element(S::zero()),
        }
    }
}

/// A rigid-body tree with loop closures, passive joints and task frames.
///
/// Every method is generic over the [`Scalar`], so the same code evaluates in `f32`, `f64` and
/// forward-mode [`crate::scalar::Dual`] numbers (exact derivatives).
pub trait RobotModel<const NQ: usize, const NA: usize, const NC: usize> {
    /// The model's name, e.g. `"scorpio-reduced"`.
    const NAME: &'static str;
    /// The URDF joint name of each entry of `q`, in order.
    const JOINT_NAMES: [&'static str; NQ];
    /// Index into `q` of each actuated joint: the selection matrix `U` (NA × NQ) has a one at
    /// `(k, ACTUATED[k])`.
    const ACTUATED: [usize; NA];
    /// Names of the task frames, indexed by the `frame` argument below.
    const TASK_FRAMES: &'static [&'static str];
    /// Effort limit of each actuated joint (N·m or N), in the order of [`Self::ACTUATED`];
    /// `f64::INFINITY` where there is none (the default). Generated models take the URDF's.
    const EFFORT_LIMITS: [f64; NA] = [f64::INFINITY; NA];
    /// Velocity limit of each joint of `q` (rad/s or m/s); `f64::INFINITY` where none.
    const VELOCITY_LIMITS: [f64; NQ] = [f64::INFINITY; NQ];
    /// Position range `[lower, upper]` of each joint of `q` (rad or m); infinite where none.
    const POSITION_LIMITS: [[f64; 2]; NQ] = [[f64::NEG_INFINITY, f64::INFINITY]; NQ];

    /// Joint-space mass matrix `M(q)` (symmetric positive definite).
    fn mass_matrix<S: Scalar>(&self, q: &SVector<S, NQ>, mass: &mut SMatrix<S, NQ, NQ>);

    /// Bias forces `b(q, q̇)`: Coriolis/centrifugal plus gravity, so that the tree's dynamics
    /// read `M q̈ + b = τ`.
    fn bias<S: Scalar>(&self, q: &SVector<S, NQ>, qd: &SVector<S, NQ>, bias: &mut SVector<S, NQ>);

    /// Inverse dynamics of the tree: `τ = M(q) q̈ + b(q, q̇)` (recursive Newton–Euler).
    fn inverse_dynamics<S: Scalar>(
        &self,
        q: &SVector<S, NQ>,
        qd: &SVector<S, NQ>,
        qdd: &SVector<S, NQ>,
        tau: &mut SVector<S, NQ>,
    );

    /// Gravitational potential energy `Σ m_i g z_i` of the tree (J), zero at base height.
    /// With `½ q̇ᵀ M q̇` it gives the total energy, which an unforced plant conserves.
    fn potential_energy<S: Scalar>(&self, q: &SVector<S, NQ>) -> S;

    /// Constraint residual `f_c(q)`: zero when every loop is closed (rows in metres) and every
    /// mimic joint sits on its relation `q_f = k q_l + c` (rows in rad or m, after the loops').
    fn loop_residual<S: Scalar>(&self, q: &SVector<S, NQ>, residual: &mut SVector<S, NC>);

    /// Constraint Jacobian `J_c = ∂f_c/∂q` (NC × NQ).
    fn constraint_jacobian<S: Scalar>(&self, q: &SVector<S, NQ>, jacobian: &mut SMatrix<S, NC, NQ>);

    /// Constraint velocity-product term `J̇_c q̇`.
    fn constraint_bias<S: Scalar>(
        &self,
        q: &SVector<S, NQ>,
        qd: &SVector<S, NQ>,
        bias: &mut SVector<S, NC>,
    );

    /// Position of task frame `frame`'s origin in the base frame.
    fn frame_position<S: Scalar>(
        &self,
        frame: usize,
        q: &SVector<S, NQ>,
    ) -> Result<Vector3<S>, ModelError>;

    /// Position, Jacobian and `J̇ q̇` of task frame `frame`'s origin.
    fn frame_kinematics<S: Scalar>(
        &self,
        frame: usize,
        q: &SVector<S, NQ>,
        qd: &SVector<S, NQ>,
        out: &mut FrameKinematics<S, NQ>,
    ) -> Result<(), ModelError>;

    /// [`Self::bias`] with its `q̇` partials: lane `k` of `bias[i]` is `∂b_i/∂q̇_k` at fixed `q`.
    ///
    /// The default runs [`Self::bias`] on dual numbers; generated models override this (and the
    /// other `_dq`/`_dqd` methods) with code that skips the derivative lanes known to be zero,
    /// giving the same numbers with fewer operations.
    fn bias_dqd<S: Scalar>(
        &self,
        q: &SVector<S, NQ>,
        qd: &SVector<S, NQ>,
        bias: &mut SVector<Dual<S, NQ>, NQ>,
    ) {
        self.bias(&constant_duals(q), &position_duals(qd), bias);
    }

    /// [`Self::inverse_dynamics`] with its `q` partials (lane `k` = `∂/∂q_k` at fixed `q̇`, `q̈`).
    fn inverse_dynamics_dq<S: Scalar>(
        &self,
        q: &SVector<S, NQ>,
        qd: &SVector<S, NQ>,
        qdd: &SVector<S, NQ>,
        tau: &mut SVector<Dual<S, NQ>, NQ>,
    ) {
        self.inverse_dynamics(
            &position_duals(q),
            &constant_duals(qd),
            &constant_duals(qdd),
            tau,
        );
    }

    /// [`Self::constraint_jacobian`] with its `q` partials (lane `k` = `∂J_c/∂q_k`).
    fn constraint_jacobian_dq<S: Scalar>(
        &self,
        q: &SVector<S, NQ>,
        jacobian: &mut SMatrix<Dual<S, NQ>, NC, NQ>,
    ) {
        self.constraint_jacobian(&position_duals(q), jacobian);
    }

    /// [`Self::constraint_bias`] with its `q` partials (lane `k` = `∂/∂q_k` at fixed `q̇`).
    fn constraint_bias_dq<S: Scalar>(
        &self,
        q: &SVector<S, NQ>,
        qd: &SVector<S, NQ>,
        bias: &mut SVector<Dual<S, NQ>, NC>,
    ) {
        self.constraint_bias(&position_duals(q), &constant_duals(qd), bias);
    }

    /// [`Self::frame_kinematics`] with its `q` partials (lane `k` = `∂/∂q_k` at fixed `q̇`).
    fn frame_kinematics_dq<S: Scalar>(
        &self,
        frame: usize,
        q: &SVector<S, NQ>,
        qd: &SVector<S, NQ>,
        out: &mut FrameKinematics<Dual<S, NQ>, NQ>,
    ) -> Result<(), ModelError> {
        self.frame_kinematics(frame, &position_duals(q), &constant_duals(qd), out)
    }

    /// Index of the task frame called `name`, if any.
    fn frame_index(name: &str) -> Option<usize> {
        Self::TASK_FRAMES.iter().position(|f| *f == name)
    }
}

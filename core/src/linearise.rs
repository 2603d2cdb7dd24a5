//! Linearisation of the constrained dynamics (13) along a nominal, discretised as (20).
//!
//! The state is `x = [q; q̇]` (`NX = 2 NQ`), the input `u = [Γ; F_c]` (`NU = NA + NC`), and
//! `q̈ = M⁻¹(UᵀΓ − J_cᵀF_c − b)`. With `σΔτ = Δt`, (20) is explicit Euler on the linearisation:
//! `A = I + Δt ∂f/∂x`, `B = Δt ∂f/∂u`. The MPC works in deviations from the nominal
//! `(x^d_i, u^d_i)` and keeps the nominal defect `d_i = x^d_i + Δt f(x^d_i, u^d_i) − x^d_{i+1}`
//! (an IK nominal is not dynamically consistent):
//! `δx_{i+1} = A_i δx_i + B_i δu_i + d_i`.
//!
//! Derivatives are exact, from forward-mode [`Dual`] numbers through the model (the dual passes
//! of [`crate::derivatives`], `NQ` lanes each, shared with the rest of the stage): with
//! `ID(q, q̇, q̈) = M q̈ + b`, differentiating `ID(q, q̇, q̈(q, q̇)) = UᵀΓ − J_c(q)ᵀF_c` gives
//! `∂q̈/∂x = −M⁻¹ (∂ID/∂x + ∂(J_cᵀF_c)/∂x)` at fixed `q̈`, and `∂q̈/∂u = M⁻¹ [Uᵀ, −J_cᵀ]`.
//!
//! Besides the dynamics, one stage also linearises what the horizon QCQP needs at the same
//! point: the loop-closure acceleration constraint with Baumgarte stabilisation, the task
//! acceleration error of the cost, and the task positions and Jacobians of the hierarchy
//! constraints.

mod rows;

use crate::derivatives::{
    forward_dynamics_derivatives, passes, DynamicsError, DynamicsWorkspace,
    ForwardDynamicsDerivatives,
};
use crate::model::{ModelError, RobotModel};
use crate::real::{all_finite, fill, lit, Real};
use crate::scalar::Dual;
use nalgebra::{RealField, SMatrix, SVector};
use rows::{row_kinematics, task_weight};

/// Why a linearisation could not be computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum LinearisationError {
    /// The model refused a query (unknown frame, non-finite input).
    Model(ModelError),
    /// `M(q)` is not positive definite at the nominal.
    SingularMassMatrix,
    /// The stacked task (or constraint) inertia could not be inverted.
    SingularTaskInertia,
    /// A row of the task specification names an axis other than 0, 1, 2.
    BadTaskAxis,
    /// A result held a NaN or an infinity.
    NonFinite,
}

impl From<ModelError> for LinearisationError {
    fn from(e: ModelError) -> Self {
        Self::Model(e)
    }
}

/// One controlled task coordinate: an axis of a task frame's origin, with its PD gains and
/// priority level (0 is the highest priority).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaskRow<T> {
    /// Index of the task frame in [`RobotModel::TASK_FRAMES`].
    pub frame: usize,
    /// Cartesian axis of the frame origin in the base frame: 0 = x, 1 = y, 2 = z.
    pub axis: usize,
    /// Priority level: rows with the same level form one task; 0 ≫ 1 ≫ ….
    pub level: usize,
    /// Proportional gain `K_p` of this row.
    pub kp: T,
    /// Derivative gain `K_v` of this row.
    pub kv: T,
    /// Weight of this row's error in the MPC cost (its task's weight).
    pub weight: T,
}

impl<T: Real> TaskRow<T> {
    /// A row of frame 0, axis x, level 0, with zero gains and weight (to fill buffers).
    pub fn zeros() -> Self {
        Self {
            frame: 0,
            axis: 0,
            level: 0,
            kp: lit(0.0),
            kv: lit(0.0),
            weight: lit(0.0),
        }
    }
}

/// Reference of the stacked task rows at one time sample (all tasks, row by row).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StackedReference<T, const NT: usize> {
    /// Desired position `x^d(t_i)` of each task row.
    pub position: SVector<T, NT>,
    /// Desired velocity `ẋ^d(t_i)`.
    pub velocity: SVector<T, NT>,
    /// Feed-forward acceleration `ẍ^d_ref(t_i)` (zero for linear interpolation).
    pub acceleration: SVector<T, NT>,
}

impl<T: RealField + Copy, const NT: usize> StackedReference<T, NT> {
    /// An all-zero reference.
    pub fn zeros() -> Self {
        Self {
            position: SVector::zeros(),
            velocity: SVector::zeros(),
            acceleration: SVector::zeros(),
        }
    }
}

/// How the task acceleration error of the cost (28)–(33) is linearised.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum CostForm {
    /// The exact first-order expansion of `a_task(x, u) − ẍ^d(x)` (all terms, including
    /// `∂(J̇q̇)/∂x` and the gravity part of `∂q̈/∂x`), used as an exact square with its x–u cross
    /// term.
    Exact,
    /// The paper's (31)–(32): only the PD part of `b` depends on `x` (`∂/∂x = [K_p J, K_v J]`),
    /// the x–u cross term of the square is dropped. The nominal value of the whole error
    /// (gravity and `J̇q̇` included) is kept in the constant, which the paper's (31) drops
    /// (`docs/paper-notes.md`, "Hierarchical MPC").
    Paper,
}

/// Exact derivatives of `q̈(x, u)` at one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AccelerationDerivatives<T, const NQ: usize, const NX: usize, const NU: usize> {
    /// `q̈` at the point.
    pub qdd: SVector<T, NQ>,
    /// `∂q̈/∂x = [∂q̈/∂q, ∂q̈/∂q̇]`.
    pub dqdd_dx: SMatrix<T, NQ, NX>,
    /// `∂q̈/∂u = M⁻¹ [Uᵀ, −J_cᵀ]`.
    pub dqdd_du: SMatrix<T, NQ, NU>,
}

impl<T: RealField + Copy, const NQ: usize, const NX: usize, const NU: usize>
    AccelerationDerivatives<T, NQ, NX, NU>
{
    /// All zeros.
    pub fn zeros() -> Self {
        Self {
            qdd: SVector::zeros(),
            dqdd_dx: SMatrix::zeros(),
            dqdd_du: SMatrix::zeros(),
        }
    }
}

/// An affine map `value + dx · δx + du · δu` with `R` output rows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AffineRows<T, const R: usize, const NX: usize, const NU: usize> {
    /// Value at the nominal.
    pub value: SVector<T, R>,
    /// Derivative with respect to the state deviation.
    pub dx: SMatrix<T, R, NX>,
    /// Derivative with respect to the input deviation.
    pub du: SMatrix<T, R, NU>,
}

impl<T: RealField + Copy, const R: usize, const NX: usize, const NU: usize>
    AffineRows<T, R, NX, NU>
{
    /// All zeros.
    pub fn zeros() -> Self {
        Self {
            value: SVector::zeros(),
            dx: SMatrix::zeros(),
            du: SMatrix::zeros(),
        }
    }
}

/// Task positions and Jacobians at a nominal state: what the hierarchy constraints (24) need.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaskGeometry<T, const NT: usize, const NQ: usize> {
    /// Residual `r = x^d − f_t(q^d)` of each task row (non-zero where the nominal misses a task).
    pub residual: SVector<T, NT>,
    /// Task position Jacobian `J = ∂f_t/∂q` at `q^d`.
    pub jacobian: SMatrix<T, NT, NQ>,
}

impl<T: RealField + Copy, const NT: usize, const NQ: usize> TaskGeometry<T, NT, NQ> {
    /// All zeros.
    pub fn zeros() -> Self {
        Self {
            residual: SVector::zeros(),
            jacobian: SMatrix::zeros(),
        }
    }
}

/// Everything the horizon QCQP needs from one stage `i` (input `u_i` acting on state `x_i`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StageLinearisation<
    T,
    const NQ: usize,
    const NX: usize,
    const NU: usize,
    const NC: usize,
    const NT: usize,
> {
    /// `A_i = I + Δt ∂f/∂x`.
    pub a: SMatrix<T, NX, NX>,
    /// `B_i = Δt ∂f/∂u`.
    pub b: SMatrix<T, NX, NU>,
    /// Nominal defect `d_i = x^d_i + Δt f(x^d_i, u^d_i) − x^d_{i+1}`.
    pub defect: SVector<T, NX>,
    /// Loop-closure acceleration constraint `J_c q̈ + J̇_c q̇ + 2α J_c q̇ + α² f_c = 0`,
    /// linearised.
    pub closure: AffineRows<T, NC, NX, NU>,
    /// Task acceleration error `a_task − ẍ^d` of the cost, linearised per [`CostForm`].
    pub task_error: AffineRows<T, NT, NX, NU>,
    /// Cost weight of the task error (stacked task inertia, or identity), symmetric PD.
    pub weight: SMatrix<T, NT, NT>,
    /// Task geometry at `x^d_i` for the hierarchy constraint on this stage's state.
    pub geometry: TaskGeometry<T, NT, NQ>,
}

impl<
        T: RealField + Copy,
        const NQ: usize,
        const NX: usize,
        const NU: usize,
        const NC: usize,
        const NT: usize,
    > StageLinearisation<T, NQ, NX, NU, NC, NT>
{
    /// All zeros.
    pub fn zeros() -> Self {
        Self {
            a: SMatrix::zeros(),
            b: SMatrix::zeros(),
            defect: SVector::zeros(),
            closure: AffineRows::zeros(),
            task_error: AffineRows::zeros(),
            weight: SMatrix::zeros(),
            geometry: TaskGeometry::zeros(),
        }
    }
}

/// The terminal stage: the PD part of the task error at `x_N`, and the hierarchy geometry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TerminalLinearisation<T, const NQ: usize, const NX: usize, const NT: usize> {
    /// `K_p (x^d − f_t(q)) + K_v (ẋ^d − J q̇)` at `x^d_N` (value) and its derivative.
    pub value: SVector<T, NT>,
    /// Derivative of the terminal error with respect to `δx_N`.
    pub dx: SMatrix<T, NT, NX>,
    /// Weight of the terminal error (as the stages').
    pub weight: SMatrix<T, NT, NT>,
    /// Task geometry at `x^d_N`.
    pub geometry: TaskGeometry<T, NT, NQ>,
}

impl<T: RealField + Copy, const NQ: usize, const NX: usize, const NT: usize>
    TerminalLinearisation<T, NQ, NX, NT>
{
    /// All zeros.
    pub fn zeros() -> Self {
        Self {
            value: SVector::zeros(),
            dx: SMatrix::zeros(),
            weight: SMatrix::zeros(),
            geometry: TaskGeometry::zeros(),
        }
    }
}

/// How the cost weight of the stacked task error is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TaskWeight<T> {
    /// The stacked constrained task inertia `Λ = (J M⁻¹ N_cᵀ Jᵀ + μ I)⁻¹` at the nominal
    /// (the paper's `Λ_{ǐ|UN_c}`), with regulariser `μ` for near-conflicting tasks.
    TaskInertia {
        /// Tikhonov term `μ` added to `Λ⁻¹` before inversion.
        regularisation: T,
    },
    /// A constant diagonal weight: each row's task weight ([`TaskRow::weight`], from
    /// [`crate::task::Task::weight`]).
    PerTask,
}

/// Constant settings of the stage linearisation (the task rows it controls are an argument of
/// its functions: the MPC derives them from its task set, [`crate::mpc::tasks::stack_rows`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearisationSettings<T> {
    /// Control sample `Δt` (s); also the Euler step of (20).
    pub dt: T,
    /// Baumgarte rate `α` (1/s) of the loop-closure acceleration constraint.
    pub baumgarte: T,
    /// Exact or paper form of the task error.
    pub cost_form: CostForm,
    /// Weight of the task error.
    pub weight: TaskWeight<T>,
}

fn split_state<T: Real, const NQ: usize, const NX: usize>(
    x: &SVector<T, NX>,
) -> (SVector<T, NQ>, SVector<T, NQ>) {
    let mut q = SVector::<T, NQ>::zeros();
    let mut qd = SVector::<T, NQ>::zeros();
    for j in 0..NQ {
        q[j] = x[j];
        qd[j] = x[NQ + j];
    }
    (q, qd)
}

impl From<DynamicsError> for LinearisationError {
    fn from(e: DynamicsError) -> Self {
        match e {
            DynamicsError::NonFiniteInput => Self::Model(ModelError::NonFiniteInput),
            DynamicsError::MassNotPositiveDefinite => Self::SingularMassMatrix,
            DynamicsError::NonFiniteResult => Self::NonFinite,
        }
    }
}

/// Exact `q̈` and its derivatives at `(x, u)` (see the module docs).
pub fn acceleration_derivatives<
    Model,
    T,
    const NQ: usize,
    const NA: usize,
    const NC: usize,
    const NX: usize,
    const NU: usize,
>(
    model: &Model,
    x: &SVector<T, NX>,
    u: &SVector<T, NU>,
    out: &mut AccelerationDerivatives<T, NQ, NX, NU>,
) -> Result<(), LinearisationError>
where
    Model: RobotModel<NQ, NA, NC>,
    T: Real,
{
    let mut ws = DynamicsWorkspace::<T, NQ, NC>::new();
    acceleration_derivatives_in::<Model, T, NQ, NA, NC, NX, NU>(model, x, u, &mut ws, out)
}

/// [`acceleration_derivatives`] with caller buffers: afterwards `ws` holds `M`'s factor, `J_c`
/// and its `q` partials at `x`.
fn acceleration_derivatives_in<
    Model,
    T,
    const NQ: usize,
    const NA: usize,
    const NC: usize,
    const NX: usize,
    const NU: usize,
>(
    model: &Model,
    x: &SVector<T, NX>,
    u: &SVector<T, NU>,
    ws: &mut DynamicsWorkspace<T, NQ, NC>,
    out: &mut AccelerationDerivatives<T, NQ, NX, NU>,
) -> Result<(), LinearisationError>
where
    Model: RobotModel<NQ, NA, NC>,
    T: Real,
{
    const { assert!(NX == 2 * NQ, "NX must be 2 NQ") };
    const { assert!(NU == NA + NC, "NU must be NA + NC") };
    // A non-finite x or u is refused by `forward_dynamics_derivatives` (its q, q̇, τ, F_c),
    // as `Model(NonFiniteInput)`, before anything is written to `out`.
    let (q, qd) = split_state::<T, NQ, NX>(x);
    // τ = UᵀΓ, F_c from the input.
    let mut tau = SVector::<T, NQ>::zeros();
    for (k, &joint) in Model::ACTUATED.iter().enumerate() {
        if let Some(t) = tau.get_mut(joint) {
            *t += u[k];
        }
    }
    let mut force = SVector::<T, NC>::zeros();
    for r in 0..NC {
        force[r] = u[NA + r];
    }
    let mut partials = ForwardDynamicsDerivatives::<T, NQ>::new();
    forward_dynamics_derivatives(model, &q, &qd, &tau, &force, ws, &mut partials)?;
    out.qdd = partials.qdd;
    for j in 0..NQ {
        for k in 0..NQ {
            out.dqdd_dx[(j, k)] = partials.dqdd_dq[(j, k)];
            out.dqdd_dx[(j, NQ + k)] = partials.dqdd_dqd[(j, k)];
        }
    }

    // ∂q̈/∂u = M⁻¹ [Uᵀ, −J_cᵀ]
    fill(&mut out.dqdd_du, lit(0.0));
    for (k, &joint) in Model::ACTUATED.iter().enumerate() {
        if joint < NQ {
            out.dqdd_du[(joint, k)] = lit(1.0);
        }
    }
    for r in 0..NC {
        for j in 0..NQ {
            out.dqdd_du[(j, NA + r)] = -ws.constraint_jacobian[(r, j)];
        }
    }
    if !ws.solve_mass_mut(&mut out.dqdd_du) {
        return Err(LinearisationError::SingularMassMatrix);
    }
    if !all_finite(&out.dqdd_du) {
        return Err(LinearisationError::NonFinite);
    }
    Ok(())
}

/// Loop closure `h = J_c q̈ + J̇_c q̇ + 2α J_c q̇ + α² f_c` and its partials at fixed `q̈`
/// (`NC × NX`). `ws` holds `J_c` and its `q` partials at `q`. Only `q` is differentiated by
/// duals: `∂f_c/∂q = J_c`, and `J̇_c q̇` is quadratic in `q̇` (`∂/∂q̇ = 2 ∂(J_c q̇)/∂q`).
#[allow(clippy::too_many_arguments)]
fn closure_partials<
    Model,
    T,
    const NQ: usize,
    const NA: usize,
    const NC: usize,
    const NX: usize,
    const NU: usize,
    const NT: usize,
>(
    model: &Model,
    alpha: T,
    q: &SVector<T, NQ>,
    qd: &SVector<T, NQ>,
    qdd: &SVector<T, NQ>,
    ws: &DynamicsWorkspace<T, NQ, NC>,
    value: &mut SVector<T, NC>,
    dx: &mut SMatrix<T, NC, NX>,
) where
    Model: RobotModel<NQ, NA, NC>,
    T: Real,
{
    let jc_dual = ws.constraint_jacobian_partials();
    let mut jcdot_qd = SVector::<Dual<T, NQ>, NC>::from_element(Dual::constant(lit(0.0)));
    passes::constraint_bias_dq(model, q, qd, &mut jcdot_qd);
    let mut fc = SVector::<T, NC>::zeros();
    model.loop_residual(q, &mut fc);
    let two_alpha = lit::<T>(2.0) * alpha;
    let alpha_sq = alpha * alpha;
    for r in 0..NC {
        let mut h = jcdot_qd[r].value + alpha_sq * fc[r];
        for j in 0..NQ {
            let jj = jc_dual[(r, j)].value;
            h += jj * qdd[j] + two_alpha * jj * qd[j];
        }
        value[r] = h;
        for k in 0..NQ {
            // ∂(J_c q̈)/∂q_k and ∂(J_c q̇)/∂q_k.
            let mut jc_qdd_dq = lit::<T>(0.0);
            let mut jc_qd_dq = lit::<T>(0.0);
            for j in 0..NQ {
                let djj = jc_dual[(r, j)].deriv[k];
                jc_qdd_dq += djj * qdd[j];
                jc_qd_dq += djj * qd[j];
            }
            let jk = jc_dual[(r, k)].value;
            dx[(r, k)] = jcdot_qd[r].deriv[k] + jc_qdd_dq + two_alpha * jc_qd_dq + alpha_sq * jk;
            dx[(r, NQ + k)] = lit::<T>(2.0) * jc_qd_dq + two_alpha * jk;
        }
    }
}

/// Linearises stage `i`: dynamics (20) with defect, loop-closure constraint, cost error and
/// hierarchy geometry, all at the nominal `(x^d_i, u^d_i)`; `x_next` is `x^d_{i+1}`.
// Eight inputs, each one of (20)'s: the model, the task rows, the settings, x^d_i, u^d_i,
// x^d_{i+1}, the reference and the output; a struct bundling them would only rename them.
#[allow(clippy::too_many_arguments)]
pub fn linearise_stage<
    Model,
    T,
    const NQ: usize,
    const NA: usize,
    const NC: usize,
    const NX: usize,
    const NU: usize,
    const NT: usize,
>(
    model: &Model,
    rows: &[TaskRow<T>; NT],
    settings: &LinearisationSettings<T>,
    x: &SVector<T, NX>,
    u: &SVector<T, NU>,
    x_next: &SVector<T, NX>,
    reference: &StackedReference<T, NT>,
    out: &mut StageLinearisation<T, NQ, NX, NU, NC, NT>,
) -> Result<(), LinearisationError>
where
    Model: RobotModel<NQ, NA, NC>,
    T: Real,
{
    let mut ws = DynamicsWorkspace::<T, NQ, NC>::new();
    let mut acc = AccelerationDerivatives::<T, NQ, NX, NU>::zeros();
    acceleration_derivatives_in::<Model, T, NQ, NA, NC, NX, NU>(model, x, u, &mut ws, &mut acc)?;
    let dt = settings.dt;
    let (q, qd) = split_state::<T, NQ, NX>(x);

    // Dynamics: A = I + Δt [[0, I], [∂q̈/∂q, ∂q̈/∂q̇]], B = Δt [[0], [∂q̈/∂u]].
    fill(&mut out.a, lit(0.0));
    fill(&mut out.b, lit(0.0));
    for k in 0..NX {
        out.a[(k, k)] = lit(1.0);
    }
    for j in 0..NQ {
        out.a[(j, NQ + j)] += dt;
        for k in 0..NX {
            out.a[(NQ + j, k)] += dt * acc.dqdd_dx[(j, k)];
        }
        for k in 0..NU {
            out.b[(NQ + j, k)] = dt * acc.dqdd_du[(j, k)];
        }
        out.defect[j] = x[j] + dt * x[NQ + j] - x_next[j];
        out.defect[NQ + j] = x[NQ + j] + dt * acc.qdd[j] - x_next[NQ + j];
    }

    // Loop closure, then the chain rule through q̈(x, u): ∂h/∂x += J_c ∂q̈/∂x, ∂h/∂u = J_c ∂q̈/∂u.
    closure_partials::<Model, T, NQ, NA, NC, NX, NU, NT>(
        model,
        settings.baumgarte,
        &q,
        &qd,
        &acc.qdd,
        &ws,
        &mut out.closure.value,
        &mut out.closure.dx,
    );
    let jc = &ws.constraint_jacobian;
    out.closure.dx.gemm(lit(1.0), jc, &acc.dqdd_dx, lit(1.0));
    out.closure.du.gemm(lit(1.0), jc, &acc.dqdd_du, lit(0.0));

    // Task acceleration error ρ = J q̈ + J̇ q̇ − (ẍ_ref + K_p (x^d − p) + K_v (ẋ^d − J q̇)).
    let kin = row_kinematics::<Model, T, NQ, NA, NC, NT>(model, rows, &q, &qd, &acc.qdd)?;
    out.task_error
        .du
        .gemm(lit(1.0), &kin.jacobian, &acc.dqdd_du, lit(0.0));
    for (r, row) in rows.iter().enumerate() {
        let desired = reference.acceleration[r]
            + row.kp * (reference.position[r] - kin.position[r])
            + row.kv * (reference.velocity[r] - kin.velocity[r]);
        out.task_error.value[r] = kin.acceleration[r] - desired;
        for k in 0..NQ {
            let (dq, dqd) = match settings.cost_form {
                CostForm::Exact => (
                    kin.acceleration_dq[(r, k)]
                        + row.kp * kin.position_dq[(r, k)]
                        + row.kv * kin.velocity_dq[(r, k)],
                    lit::<T>(2.0) * kin.velocity_dq[(r, k)] + row.kv * kin.jacobian[(r, k)],
                ),
                CostForm::Paper => (row.kp * kin.jacobian[(r, k)], row.kv * kin.jacobian[(r, k)]),
            };
            out.task_error.dx[(r, k)] = dq;
            out.task_error.dx[(r, NQ + k)] = dqd;
        }
        out.geometry.residual[r] = reference.position[r] - kin.position[r];
    }
    if settings.cost_form == CostForm::Exact {
        out.task_error
            .dx
            .gemm(lit(1.0), &kin.jacobian, &acc.dqdd_dx, lit(1.0));
    }
    out.geometry.jacobian = kin.jacobian;
    task_weight(&settings.weight, rows, &kin.jacobian, &ws, &mut out.weight)?;

    let finite = all_finite(&out.a)
        && all_finite(&out.b)
        && all_finite(&out.defect)
        && all_finite(&out.closure.dx)
        && all_finite(&out.closure.du)
        && all_finite(&out.closure.value)
        && all_finite(&out.task_error.dx)
        && all_finite(&out.task_error.du)
        && all_finite(&out.task_error.value)
        && all_finite(&out.weight);
    if finite {
        Ok(())
    } else {
        Err(LinearisationError::NonFinite)
    }
}

/// Linearises the terminal stage at `x^d_N`: the PD error `K_p (x^d − f_t) + K_v (ẋ^d − J q̇)`
/// (the part of the paper's `ℓ_f = bᵀΛb` that depends on the state) and the hierarchy geometry.
pub fn linearise_terminal<
    Model,
    T,
    const NQ: usize,
    const NA: usize,
    const NC: usize,
    const NX: usize,
    const NT: usize,
>(
    model: &Model,
    rows: &[TaskRow<T>; NT],
    settings: &LinearisationSettings<T>,
    x: &SVector<T, NX>,
    reference: &StackedReference<T, NT>,
    out: &mut TerminalLinearisation<T, NQ, NX, NT>,
) -> Result<(), LinearisationError>
where
    Model: RobotModel<NQ, NA, NC>,
    T: Real,
{
    const { assert!(NX == 2 * NQ, "NX must be 2 NQ") };
    if !all_finite(x) {
        return Err(LinearisationError::Model(ModelError::NonFiniteInput));
    }
    let (q, qd) = split_state::<T, NQ, NX>(x);
    let qdd = SVector::<T, NQ>::zeros();
    let kin = row_kinematics::<Model, T, NQ, NA, NC, NT>(model, rows, &q, &qd, &qdd)?;
    for (r, row) in rows.iter().enumerate() {
        out.value[r] = row.kp * (reference.position[r] - kin.position[r])
            + row.kv * (reference.velocity[r] - kin.velocity[r]);
        for k in 0..NQ {
            out.dx[(r, k)] = -(row.kp * kin.position_dq[(r, k)] + row.kv * kin.velocity_dq[(r, k)]);
            out.dx[(r, NQ + k)] = -(row.kv * kin.jacobian[(r, k)]);
        }
        out.geometry.residual[r] = reference.position[r] - kin.position[r];
    }
    out.geometry.jacobian = kin.jacobian;
    let mut ws = DynamicsWorkspace::<T, NQ, NC>::new();
    if matches!(settings.weight, TaskWeight::TaskInertia { .. }) {
        ws.load_mass::<Model, NA>(model, &q)?;
    }
    task_weight(&settings.weight, rows, &kin.jacobian, &ws, &mut out.weight)?;
    if all_finite(&out.value) && all_finite(&out.dx) && all_finite(&out.weight) {
        Ok(())
    } else {
        Err(LinearisationError::NonFinite)
    }
}

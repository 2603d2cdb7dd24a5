//! Linearisation of the constrained dynamics (13) along a nominal, discretised as (20).
//!
//! The state is `x = [q; q̇]` (`NX = 2 NQ`), the input `u = [Γ; F_c]` (`NU = NA + NC`), and
//! `q̈ = M⁻¹(UᵀΓ − J_cᵀF_c − b)`. With `σΔτ = Δt`, (20) is explicit Euler on the linearisation:
//! `A = I + Δt ∂f/∂x`, `B = Δt ∂f/∂u`. The MPC works in deviations from the nominal
//! `(x^d_i, u^d_i)` and keeps the nominal defect `d_i = x^d_i + Δt f(x^d_i, u^d_i) − x^d_{i+1}`
//! (an IK nominal is not dynamically consistent):
//! `δx_{i+1} = A_i δx_i + B_i δu_i + d_i`.
//!
//! Derivatives are exact, from forward-mode [`Dual`] numbers through the model: with
//! `ID(q, q̇, q̈) = M q̈ + b`, differentiating `ID(q, q̇, q̈(q, q̇)) = UᵀΓ − J_c(q)ᵀF_c` gives
//! `∂q̈/∂x = −M⁻¹ (∂ID/∂x + ∂(J_cᵀF_c)/∂x)` at fixed `q̈`, and `∂q̈/∂u = M⁻¹ [Uᵀ, −J_cᵀ]`.
//!
//! Besides the dynamics, one stage also linearises what the horizon QCQP needs at the same
//! point: the loop-closure acceleration constraint with Baumgarte stabilisation, the task
//! acceleration error of the cost, and the task positions and Jacobians of the hierarchy
//! constraints.

use crate::model::{FrameKinematics, ModelError, RobotModel};
use crate::scalar::{Dual, Scalar};
use nalgebra::{RealField, SMatrix, SVector};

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
    /// (gravity and `J̇q̇` included) is kept in the constant (DESIGN §3 item 4).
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
    /// A constant diagonal weight per priority level (index = level; missing levels get 1).
    PerLevel([T; 4]),
}

/// Constant settings of the stage linearisation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearisationSettings<T, const NT: usize> {
    /// The controlled task rows, stacked in this order.
    pub tasks: [TaskRow<T>; NT],
    /// Control sample `Δt` (s); also the Euler step of (20).
    pub dt: T,
    /// Baumgarte rate `α` (1/s) of the loop-closure acceleration constraint.
    pub baumgarte: T,
    /// Exact or paper form of the task error.
    pub cost_form: CostForm,
    /// Weight of the task error.
    pub weight: TaskWeight<T>,
}

fn cst<T: Scalar>(v: f64) -> T {
    <T as Scalar>::from_f64(v)
}

fn zero<T: Scalar>() -> T {
    <T as Scalar>::zero()
}

fn one<T: Scalar>() -> T {
    <T as Scalar>::one()
}

type D<T, const N: usize> = Dual<T, N>;

/// The `q` part of `x` as seeded duals (directions `0..NQ` for `q`, `NQ..2NQ` for `q̇`).
fn seeded_state<T: Scalar, const NQ: usize, const NX: usize>(
    x: &SVector<T, NX>,
) -> (SVector<D<T, NX>, NQ>, SVector<D<T, NX>, NQ>) {
    let mut q = SVector::<D<T, NX>, NQ>::from_element(D::constant(zero::<T>()));
    let mut qd = q;
    for j in 0..NQ {
        q[j] = D::variable(x[j], j);
        qd[j] = D::variable(x[NQ + j], NQ + j);
    }
    (q, qd)
}

fn split_state<T: RealField + Copy, const NQ: usize, const NX: usize>(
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

fn all_finite<T: Scalar, const R: usize, const C: usize>(m: &SMatrix<T, R, C>) -> bool {
    m.iter().all(|v| v.real().is_finite())
}

/// Exact `q̈` and its derivatives at `(x, u)`; also returns `J_c` and the Cholesky factor
/// of `M` via `out`-style buffers the caller does not need to keep.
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
    T: RealField + Scalar + Copy,
{
    const { assert!(NX == 2 * NQ, "NX must be 2 NQ") };
    const { assert!(NU == NA + NC, "NU must be NA + NC") };
    if !all_finite(x) || !all_finite(u) {
        return Err(LinearisationError::Model(ModelError::NonFiniteInput));
    }
    let (q, qd) = split_state::<T, NQ, NX>(x);
    let mut mass = SMatrix::<T, NQ, NQ>::zeros();
    model.mass_matrix(&q, &mut mass);
    let mut bias = SVector::<T, NQ>::zeros();
    model.bias(&q, &qd, &mut bias);
    let mut jc = SMatrix::<T, NC, NQ>::zeros();
    model.constraint_jacobian(&q, &mut jc);
    let chol = mass
        .cholesky()
        .ok_or(LinearisationError::SingularMassMatrix)?;

    // rhs = UᵀΓ − J_cᵀF_c − b
    let mut rhs = -bias;
    for (k, &joint) in Model::ACTUATED.iter().enumerate() {
        if let Some(r) = rhs.get_mut(joint) {
            *r += u[k];
        }
    }
    for r in 0..NC {
        let f = u[NA + r];
        for j in 0..NQ {
            rhs[j] -= jc[(r, j)] * f;
        }
    }
    out.qdd = rhs;
    chol.solve_mut(&mut out.qdd);

    // Partials at fixed q̈: ∂ID/∂x + ∂(J_cᵀF_c)/∂x, as an NQ × NX matrix.
    let (qdual, qddual) = seeded_state::<T, NQ, NX>(x);
    let qdd_const = out.qdd.map(D::<T, NX>::constant);
    let mut id = SVector::<D<T, NX>, NQ>::from_element(D::constant(zero::<T>()));
    model.inverse_dynamics(&qdual, &qddual, &qdd_const, &mut id);
    let mut jc_dual = SMatrix::<D<T, NX>, NC, NQ>::from_element(D::constant(zero::<T>()));
    model.constraint_jacobian(&qdual, &mut jc_dual);
    for j in 0..NQ {
        let mut g = id[j];
        for r in 0..NC {
            g += jc_dual[(r, j)] * D::constant(u[NA + r]);
        }
        for k in 0..NX {
            out.dqdd_dx[(j, k)] = -g.deriv[k];
        }
    }
    chol.solve_mut(&mut out.dqdd_dx);

    // ∂q̈/∂u = M⁻¹ [Uᵀ, −J_cᵀ]
    out.dqdd_du.fill(zero::<T>());
    for (k, &joint) in Model::ACTUATED.iter().enumerate() {
        if joint < NQ {
            out.dqdd_du[(joint, k)] = one::<T>();
        }
    }
    for r in 0..NC {
        for j in 0..NQ {
            out.dqdd_du[(j, NA + r)] = -jc[(r, j)];
        }
    }
    chol.solve_mut(&mut out.dqdd_du);

    if !all_finite(&out.qdd) || !all_finite(&out.dqdd_dx) || !all_finite(&out.dqdd_du) {
        return Err(LinearisationError::NonFinite);
    }
    Ok(())
}

/// Dual-number kinematics of every task row at one state: position, Jacobian row and
/// velocity `J q̇` with derivatives in `x`, plus `J̇ q̇`.
struct RowKinematics<T: Scalar, const NT: usize, const NQ: usize, const NX: usize> {
    position: [D<T, NX>; NT],
    velocity: [D<T, NX>; NT],
    /// `J(q) q̈_const + J̇ q̇` when an acceleration was given, else `J̇q̇`.
    acceleration: [D<T, NX>; NT],
    jacobian: SMatrix<T, NT, NQ>,
}

fn row_kinematics<
    Model,
    T,
    const NQ: usize,
    const NA: usize,
    const NC: usize,
    const NX: usize,
    const NT: usize,
>(
    model: &Model,
    tasks: &[TaskRow<T>; NT],
    x: &SVector<T, NX>,
    qdd: &SVector<T, NQ>,
) -> Result<RowKinematics<T, NT, NQ, NX>, LinearisationError>
where
    Model: RobotModel<NQ, NA, NC>,
    T: RealField + Scalar + Copy,
{
    let (qdual, qddual) = seeded_state::<T, NQ, NX>(x);
    let dzero = D::<T, NX>::constant(zero::<T>());
    let mut out = RowKinematics {
        position: [dzero; NT],
        velocity: [dzero; NT],
        acceleration: [dzero; NT],
        jacobian: SMatrix::zeros(),
    };
    let mut kin = FrameKinematics::<D<T, NX>, NQ>::zeros();
    let mut loaded: Option<usize> = None;
    for (r, row) in tasks.iter().enumerate() {
        if row.axis > 2 {
            return Err(LinearisationError::BadTaskAxis);
        }
        if loaded != Some(row.frame) {
            model.frame_kinematics(row.frame, &qdual, &qddual, &mut kin)?;
            loaded = Some(row.frame);
        }
        out.position[r] = kin.position[row.axis];
        let mut vel = dzero;
        let mut acc = kin.bias[row.axis];
        for j in 0..NQ {
            let jj = kin.jacobian[(row.axis, j)];
            vel += jj * qddual[j];
            acc += jj * D::constant(qdd[j]);
            out.jacobian[(r, j)] = jj.value;
        }
        out.velocity[r] = vel;
        out.acceleration[r] = acc;
    }
    Ok(out)
}

/// `Λ = (J M⁻¹ N_cᵀ Jᵀ + μI)⁻¹` for the stacked task rows, or the per-level diagonal.
fn task_weight<Model, T, const NQ: usize, const NA: usize, const NC: usize, const NT: usize>(
    model: &Model,
    settings_weight: &TaskWeight<T>,
    tasks: &[TaskRow<T>; NT],
    q: &SVector<T, NQ>,
    jacobian: &SMatrix<T, NT, NQ>,
    out: &mut SMatrix<T, NT, NT>,
) -> Result<(), LinearisationError>
where
    Model: RobotModel<NQ, NA, NC>,
    T: RealField + Scalar + Copy,
{
    match settings_weight {
        TaskWeight::PerLevel(levels) => {
            out.fill(zero::<T>());
            for (r, row) in tasks.iter().enumerate() {
                out[(r, r)] = levels.get(row.level).copied().unwrap_or(one::<T>());
            }
            Ok(())
        }
        TaskWeight::TaskInertia { regularisation } => {
            let mut mass = SMatrix::<T, NQ, NQ>::zeros();
            model.mass_matrix(q, &mut mass);
            let chol = mass
                .cholesky()
                .ok_or(LinearisationError::SingularMassMatrix)?;
            let mut jc = SMatrix::<T, NC, NQ>::zeros();
            model.constraint_jacobian(q, &mut jc);
            let minv_jt = chol.solve(&jacobian.transpose()); // NQ × NT
            let minv_jct = chol.solve(&jc.transpose()); // NQ × NC
            let lambda_c_inv = jc * minv_jct; // NC × NC
            let lambda_c_chol = lambda_c_inv
                .cholesky()
                .ok_or(LinearisationError::SingularTaskInertia)?;
            let jc_minv_jt = jc * minv_jt; // NC × NT
            let corr = lambda_c_chol.solve(&jc_minv_jt); // NC × NT
            let mut inv = jacobian * minv_jt - jc_minv_jt.transpose() * corr;
            for r in 0..NT {
                inv[(r, r)] += *regularisation;
            }
            let inv = (inv + inv.transpose()) * cst::<T>(0.5);
            let chol = inv
                .cholesky()
                .ok_or(LinearisationError::SingularTaskInertia)?;
            *out = chol.inverse();
            Ok(())
        }
    }
}

/// Linearises stage `i`: dynamics (20) with defect, loop-closure constraint, cost error and
/// hierarchy geometry, all at the nominal `(x^d_i, u^d_i)`; `x_next` is `x^d_{i+1}`.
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
    settings: &LinearisationSettings<T, NT>,
    x: &SVector<T, NX>,
    u: &SVector<T, NU>,
    x_next: &SVector<T, NX>,
    reference: &StackedReference<T, NT>,
    out: &mut StageLinearisation<T, NQ, NX, NU, NC, NT>,
) -> Result<(), LinearisationError>
where
    Model: RobotModel<NQ, NA, NC>,
    T: RealField + Scalar + Copy,
{
    let mut acc = AccelerationDerivatives::<T, NQ, NX, NU>::zeros();
    acceleration_derivatives::<Model, T, NQ, NA, NC, NX, NU>(model, x, u, &mut acc)?;
    let dt = settings.dt;

    // Dynamics: A = I + Δt [[0, I], [∂q̈/∂q, ∂q̈/∂q̇]], B = Δt [[0], [∂q̈/∂u]].
    out.a.fill(zero::<T>());
    out.b.fill(zero::<T>());
    for k in 0..NX {
        out.a[(k, k)] = one::<T>();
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

    // Loop closure: h = J_c q̈ + J̇_c q̇ + 2α J_c q̇ + α² f_c, partials at fixed q̈ by duals.
    let (qdual, qddual) = seeded_state::<T, NQ, NX>(x);
    let dzero = D::<T, NX>::constant(zero::<T>());
    let mut jc_dual = SMatrix::<D<T, NX>, NC, NQ>::from_element(dzero);
    model.constraint_jacobian(&qdual, &mut jc_dual);
    let mut jcdot_qd = SVector::<D<T, NX>, NC>::from_element(dzero);
    model.constraint_bias(&qdual, &qddual, &mut jcdot_qd);
    let mut fc = SVector::<D<T, NX>, NC>::from_element(dzero);
    model.loop_residual(&qdual, &mut fc);
    let alpha = D::<T, NX>::constant(settings.baumgarte);
    let two = D::<T, NX>::constant(cst(2.0));
    for r in 0..NC {
        let mut h = jcdot_qd[r] + alpha * alpha * fc[r];
        let mut jc_qd = dzero;
        for j in 0..NQ {
            h += jc_dual[(r, j)] * D::constant(acc.qdd[j]);
            jc_qd += jc_dual[(r, j)] * qddual[j];
        }
        h += two * alpha * jc_qd;
        out.closure.value[r] = h.value;
        for k in 0..NX {
            let mut total = h.deriv[k];
            for j in 0..NQ {
                total += jc_dual[(r, j)].value * acc.dqdd_dx[(j, k)];
            }
            out.closure.dx[(r, k)] = total;
        }
        for k in 0..NU {
            let mut total = zero::<T>();
            for j in 0..NQ {
                total += jc_dual[(r, j)].value * acc.dqdd_du[(j, k)];
            }
            out.closure.du[(r, k)] = total;
        }
    }

    // Task acceleration error ρ = J q̈ + J̇ q̇ − (ẍ_ref + K_p (x^d − x) + K_v (ẋ^d − ẋ)).
    let kin = row_kinematics::<Model, T, NQ, NA, NC, NX, NT>(model, &settings.tasks, x, &acc.qdd)?;
    for (r, row) in settings.tasks.iter().enumerate() {
        let kp = D::<T, NX>::constant(row.kp);
        let kv = D::<T, NX>::constant(row.kv);
        let desired = D::constant(reference.acceleration[r])
            + kp * (D::constant(reference.position[r]) - kin.position[r])
            + kv * (D::constant(reference.velocity[r]) - kin.velocity[r]);
        let err = kin.acceleration[r] - desired;
        out.task_error.value[r] = err.value;
        for k in 0..NU {
            let mut total = zero::<T>();
            for j in 0..NQ {
                total += kin.jacobian[(r, j)] * acc.dqdd_du[(j, k)];
            }
            out.task_error.du[(r, k)] = total;
        }
        for k in 0..NX {
            out.task_error.dx[(r, k)] = match settings.cost_form {
                CostForm::Exact => {
                    let mut total = err.deriv[k];
                    for j in 0..NQ {
                        total += kin.jacobian[(r, j)] * acc.dqdd_dx[(j, k)];
                    }
                    total
                }
                CostForm::Paper => {
                    if k < NQ {
                        row.kp * kin.jacobian[(r, k)]
                    } else {
                        row.kv * kin.jacobian[(r, k - NQ)]
                    }
                }
            };
        }
        out.geometry.residual[r] = reference.position[r] - kin.position[r].value;
    }
    out.geometry.jacobian = kin.jacobian;
    let (q, _) = split_state::<T, NQ, NX>(x);
    task_weight::<Model, T, NQ, NA, NC, NT>(
        model,
        &settings.weight,
        &settings.tasks,
        &q,
        &kin.jacobian,
        &mut out.weight,
    )?;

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
    settings: &LinearisationSettings<T, NT>,
    x: &SVector<T, NX>,
    reference: &StackedReference<T, NT>,
    out: &mut TerminalLinearisation<T, NQ, NX, NT>,
) -> Result<(), LinearisationError>
where
    Model: RobotModel<NQ, NA, NC>,
    T: RealField + Scalar + Copy,
{
    const { assert!(NX == 2 * NQ, "NX must be 2 NQ") };
    if !all_finite(x) {
        return Err(LinearisationError::Model(ModelError::NonFiniteInput));
    }
    let qdd = SVector::<T, NQ>::zeros();
    let kin = row_kinematics::<Model, T, NQ, NA, NC, NX, NT>(model, &settings.tasks, x, &qdd)?;
    for (r, row) in settings.tasks.iter().enumerate() {
        let kp = D::<T, NX>::constant(row.kp);
        let kv = D::<T, NX>::constant(row.kv);
        let pd = kp * (D::constant(reference.position[r]) - kin.position[r])
            + kv * (D::constant(reference.velocity[r]) - kin.velocity[r]);
        out.value[r] = pd.value;
        for k in 0..NX {
            out.dx[(r, k)] = pd.deriv[k];
        }
        out.geometry.residual[r] = reference.position[r] - kin.position[r].value;
    }
    out.geometry.jacobian = kin.jacobian;
    let (q, _) = split_state::<T, NQ, NX>(x);
    task_weight::<Model, T, NQ, NA, NC, NT>(
        model,
        &settings.weight,
        &settings.tasks,
        &q,
        &kin.jacobian,
        &mut out.weight,
    )?;
    if all_finite(&out.value) && all_finite(&out.dx) && all_finite(&out.weight) {
        Ok(())
    } else {
        Err(LinearisationError::NonFinite)
    }
}

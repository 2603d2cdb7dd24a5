//! The simulated robot: the full nonlinear constrained dynamics (1)–(2), integrated by RK4.
//!
//! The plant deliberately does not reuse `hmpc_core::constrained`: it solves the KKT system
//!
//! ```text
//! [ M    J_cᵀ ] [ q̈  ]   [ Uᵀ Γ − b                          ]
//! [ J_c  0    ] [ F_c ] = [ −J̇_c q̇ − 2ω J_c q̇ − ω² f_c(q)    ]
//! ```
//!
//! by dense LU, so the controller's model of the constraint force (3) is checked against an
//! independent computation. The second row is the closure at acceleration level with Baumgarte
//! stabilisation (natural frequency `ω`, critically damped), which holds the loop drift down;
//! an optional projection after every step puts `q` back on `f_c = 0` (Gauss–Newton) and `q̇`
//! on `J_c q̇ = 0` (the `M`-weighted, kinetic-energy-minimal correction).
//!
//! The command is held constant (zero-order hold) over each [`Plant::advance`] call, which takes
//! as many fixed RK4 steps as fit into the control period.

use hmpc_core::model::{ModelError, RobotModel};
use nalgebra::{DMatrix, DVector, SMatrix, SVector};
use std::fmt;

/// Settings of the plant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantSettings {
    /// RK4 step, seconds (default 1 ms).
    pub step: f64,
    /// Baumgarte natural frequency `ω`, rad/s (`0` disables; default 50).
    pub baumgarte_frequency: f64,
    /// Project `q` and `q̇` back onto the constraint manifold after every step (default off).
    pub projection: bool,
    /// How the simulated robot differs from the controllers' model (default: not at all).
    pub mismatch: Mismatch,
}

impl Default for PlantSettings {
    fn default() -> Self {
        Self {
            step: 1e-3,
            baumgarte_frequency: 50.0,
            projection: false,
            mismatch: Mismatch::NONE,
        }
    }
}

/// Model–plant mismatch, in the plant only (the controllers keep the nominal model).
///
/// Every link's mass and inertia scaled by `mass_scale` scales `M` and `b` alike (gravity and
/// Coriolis terms are linear in the inertial parameters). A point `payload` of mass `m` at task
/// frame `payload_frame` adds `m JᵀJ` to `M` and `m Jᵀ(J̇q̇ + g e_z)` to `b` (`J` that frame's
/// point Jacobian): the dynamics of a point mass carried by the frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mismatch {
    /// Factor on every link's mass and inertia (1: the model's).
    pub mass_scale: f64,
    /// Payload mass, kg (0: none).
    pub payload: f64,
    /// Task frame carrying the payload.
    pub payload_frame: usize,
}

impl Mismatch {
    /// No mismatch.
    pub const NONE: Self = Self {
        mass_scale: 1.0,
        payload: 0.0,
        payload_frame: 0,
    };

    /// `M` and `b` of the plant from the model's (unchanged, bit for bit, when there is none).
    fn apply<R, const NQ: usize, const NA: usize, const NC: usize>(
        &self,
        model: &R,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
        m: &mut SMatrix<f64, NQ, NQ>,
        b: &mut SVector<f64, NQ>,
    ) -> Option<()>
    where
        R: RobotModel<NQ, NA, NC>,
    {
        if self.mass_scale != 1.0 {
            *m *= self.mass_scale;
            *b *= self.mass_scale;
        }
        if self.payload != 0.0 {
            let mut k = hmpc_core::model::FrameKinematics::<f64, NQ>::zeros();
            model
                .frame_kinematics(self.payload_frame, q, qd, &mut k)
                .ok()?;
            let mut force = k.bias;
            force.z += GRAVITY;
            *m += k.jacobian.transpose() * k.jacobian * self.payload;
            *b += k.jacobian.transpose() * force * self.payload;
        }
        Some(())
    }
}

/// Gravity of the generated models (m/s², along −z).
const GRAVITY: f64 = 9.81;

/// Why the plant could not advance.
#[derive(Clone, Debug, PartialEq)]
pub enum PlantError {
    /// A setting is out of range (named).
    BadSettings(&'static str),
    /// The initial state, the command or the duration held a NaN or an infinity, or the duration was negative.
    NonFiniteInput(&'static str),
    /// The KKT matrix was singular (constraint Jacobian rank deficient) at time `t`.
    Singular {
        /// Simulation time, seconds.
        t: f64,
    },
    /// The state became non-finite at time `t`.
    Diverged {
        /// Simulation time, seconds.
        t: f64,
    },
    /// The model rejected a query.
    Model(ModelError),
}

impl fmt::Display for PlantError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlantError::BadSettings(what) => write!(f, "bad plant setting: {what}"),
            PlantError::NonFiniteInput(what) => {
                write!(f, "non-finite or invalid plant input: {what}")
            }
            PlantError::Singular { t } => {
                write!(
                    f,
                    "constraint Jacobian rank deficient (singular KKT) at t = {t:.4} s"
                )
            }
            PlantError::Diverged { t } => {
                write!(f, "plant state became non-finite at t = {t:.4} s")
            }
            PlantError::Model(e) => write!(f, "model error: {e:?}"),
        }
    }
}

impl std::error::Error for PlantError {}

/// Constrained acceleration and constraint force at `(q, q̇)` under joint torque `τ = UᵀΓ`,
/// by the KKT system above (`baumgarte_frequency = 0` gives the exact (2)).
pub fn constrained_acceleration<R, const NQ: usize, const NA: usize, const NC: usize>(
    model: &R,
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
    tau: &SVector<f64, NQ>,
    baumgarte_frequency: f64,
) -> Option<(SVector<f64, NQ>, SVector<f64, NC>)>
where
    R: RobotModel<NQ, NA, NC>,
{
    constrained_acceleration_of::<R, NQ, NA, NC>(
        model,
        &Mismatch::NONE,
        q,
        qd,
        tau,
        baumgarte_frequency,
    )
}

/// [`constrained_acceleration`] of the plant that differs from `model` by `mismatch`.
pub fn constrained_acceleration_of<R, const NQ: usize, const NA: usize, const NC: usize>(
    model: &R,
    mismatch: &Mismatch,
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
    tau: &SVector<f64, NQ>,
    baumgarte_frequency: f64,
) -> Option<(SVector<f64, NQ>, SVector<f64, NC>)>
where
    R: RobotModel<NQ, NA, NC>,
{
    let mut m = SMatrix::<f64, NQ, NQ>::zeros();
    let mut b = SVector::<f64, NQ>::zeros();
    let mut jc = SMatrix::<f64, NC, NQ>::zeros();
    let mut jdqd = SVector::<f64, NC>::zeros();
    let mut residual = SVector::<f64, NC>::zeros();
    model.mass_matrix(q, &mut m);
    model.bias(q, qd, &mut b);
    mismatch.apply::<R, NQ, NA, NC>(model, q, qd, &mut m, &mut b)?;
    model.constraint_jacobian(q, &mut jc);
    model.constraint_bias(q, qd, &mut jdqd);
    model.loop_residual(q, &mut residual);
    let w = baumgarte_frequency;
    let n = NQ + NC;
    let mut kkt = DMatrix::<f64>::zeros(n, n);
    kkt.view_mut((0, 0), (NQ, NQ)).copy_from(&m);
    kkt.view_mut((0, NQ), (NQ, NC)).copy_from(&jc.transpose());
    kkt.view_mut((NQ, 0), (NC, NQ)).copy_from(&jc);
    let mut rhs = DVector::<f64>::zeros(n);
    rhs.rows_mut(0, NQ).copy_from(&(tau - b));
    let closure = -jdqd - (jc * qd) * (2.0 * w) - residual * (w * w);
    rhs.rows_mut(NQ, NC).copy_from(&closure);
    let x = kkt.lu().solve(&rhs)?;
    if !x.iter().all(|v| v.is_finite()) {
        return None;
    }
    let qdd = SVector::<f64, NQ>::from_iterator(x.rows(0, NQ).iter().copied());
    let fc = SVector::<f64, NC>::from_iterator(x.rows(NQ, NC).iter().copied());
    Some((qdd, fc))
}

/// `Uᵀ Γ` for model `R`.
pub fn joint_torque<R, const NQ: usize, const NA: usize, const NC: usize>(
    gamma: &SVector<f64, NA>,
) -> SVector<f64, NQ>
where
    R: RobotModel<NQ, NA, NC>,
{
    let mut tau = SVector::<f64, NQ>::zeros();
    for (k, &j) in R::ACTUATED.iter().enumerate() {
        if j < NQ {
            tau[j] += gamma[k];
        }
    }
    tau
}

/// The simulated robot and its state.
#[derive(Clone, Debug)]
pub struct Plant<R, const NQ: usize, const NA: usize, const NC: usize> {
    model: R,
    settings: PlantSettings,
    q: SVector<f64, NQ>,
    qd: SVector<f64, NQ>,
    time: f64,
    max_loop_residual: f64,
    steps_taken: u64,
}

impl<R, const NQ: usize, const NA: usize, const NC: usize> Plant<R, NQ, NA, NC>
where
    R: RobotModel<NQ, NA, NC>,
{
    /// A plant at `(q0, q̇0)`, time 0.
    pub fn new(
        model: R,
        q0: SVector<f64, NQ>,
        qd0: SVector<f64, NQ>,
        settings: PlantSettings,
    ) -> Result<Self, PlantError> {
        if !(settings.step.is_finite() && settings.step > 0.0) {
            return Err(PlantError::BadSettings("step must be finite and > 0"));
        }
        if !(settings.baumgarte_frequency.is_finite() && settings.baumgarte_frequency >= 0.0) {
            return Err(PlantError::BadSettings(
                "baumgarte_frequency must be finite and >= 0",
            ));
        }
        let mm = settings.mismatch;
        if !(mm.mass_scale.is_finite() && mm.mass_scale > 0.0) {
            return Err(PlantError::BadSettings(
                "mismatch.mass_scale must be finite and > 0",
            ));
        }
        if !(mm.payload.is_finite() && mm.payload >= 0.0) {
            return Err(PlantError::BadSettings(
                "mismatch.payload must be finite and >= 0",
            ));
        }
        if mm.payload > 0.0 && mm.payload_frame >= R::TASK_FRAMES.len() {
            return Err(PlantError::BadSettings(
                "mismatch.payload_frame is not a task frame",
            ));
        }
        if !(q0.iter().chain(qd0.iter()).all(|v| v.is_finite())) {
            return Err(PlantError::NonFiniteInput("initial state"));
        }
        let mut plant = Self {
            model,
            settings,
            q: q0,
            qd: qd0,
            time: 0.0,
            max_loop_residual: 0.0,
            steps_taken: 0,
        };
        plant.max_loop_residual = plant.loop_residual_norm();
        Ok(plant)
    }

    /// The model.
    pub fn model(&self) -> &R {
        &self.model
    }

    /// The settings.
    pub fn settings(&self) -> &PlantSettings {
        &self.settings
    }

    /// Joint positions.
    pub fn q(&self) -> &SVector<f64, NQ> {
        &self.q
    }

    /// Joint velocities.
    pub fn qd(&self) -> &SVector<f64, NQ> {
        &self.qd
    }

    /// Simulation time, seconds.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Number of RK4 steps taken.
    pub fn steps_taken(&self) -> u64 {
        self.steps_taken
    }

    /// `‖f_c(q)‖` (Euclidean, metres) now.
    pub fn loop_residual_norm(&self) -> f64 {
        let mut r = SVector::<f64, NC>::zeros();
        self.model.loop_residual(&self.q, &mut r);
        r.norm()
    }

    /// Largest `‖f_c(q)‖` seen at any RK4 step so far.
    pub fn max_loop_residual(&self) -> f64 {
        self.max_loop_residual
    }

    /// Constraint force the plant applies at the current state under command `gamma`.
    pub fn constraint_force(
        &self,
        gamma: &SVector<f64, NA>,
    ) -> Result<SVector<f64, NC>, PlantError> {
        let tau = joint_torque::<R, NQ, NA, NC>(gamma);
        constrained_acceleration_of::<R, NQ, NA, NC>(
            &self.model,
            &self.settings.mismatch,
            &self.q,
            &self.qd,
            &tau,
            self.settings.baumgarte_frequency,
        )
        .map(|(_, fc)| fc)
        .ok_or(PlantError::Singular { t: self.time })
    }

    /// Holds `gamma` for `duration` seconds (zero-order hold): `round(duration / step)` RK4
    /// steps (at least one for a positive duration).
    pub fn advance(&mut self, gamma: &SVector<f64, NA>, duration: f64) -> Result<(), PlantError> {
        if !gamma.iter().all(|v| v.is_finite()) {
            return Err(PlantError::NonFiniteInput("command"));
        }
        if !(duration.is_finite() && duration >= 0.0) {
            return Err(PlantError::NonFiniteInput("duration"));
        }
        if duration == 0.0 {
            return Ok(());
        }
        let steps = ((duration / self.settings.step).round() as u64).max(1);
        let h = duration / steps as f64;
        let tau = joint_torque::<R, NQ, NA, NC>(gamma);
        for _ in 0..steps {
            self.rk4_step(&tau, h)?;
        }
        Ok(())
    }

    fn derivative(
        &self,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
        tau: &SVector<f64, NQ>,
    ) -> Result<SVector<f64, NQ>, PlantError> {
        constrained_acceleration_of::<R, NQ, NA, NC>(
            &self.model,
            &self.settings.mismatch,
            q,
            qd,
            tau,
            self.settings.baumgarte_frequency,
        )
        .map(|(qdd, _)| qdd)
        .ok_or(PlantError::Singular { t: self.time })
    }

    fn rk4_step(&mut self, tau: &SVector<f64, NQ>, h: f64) -> Result<(), PlantError> {
        let (q, v) = (self.q, self.qd);
        let a1 = self.derivative(&q, &v, tau)?;
        let (q2, v2) = (q + v * (h / 2.0), v + a1 * (h / 2.0));
        let a2 = self.derivative(&q2, &v2, tau)?;
        let (q3, v3) = (q + v2 * (h / 2.0), v + a2 * (h / 2.0));
        let a3 = self.derivative(&q3, &v3, tau)?;
        let (q4, v4) = (q + v3 * h, v + a3 * h);
        let a4 = self.derivative(&q4, &v4, tau)?;
        self.q = q + (v + v2 * 2.0 + v3 * 2.0 + v4) * (h / 6.0);
        self.qd = v + (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (h / 6.0);
        self.time += h;
        self.steps_taken += 1;
        if self.settings.projection {
            self.project()?;
        }
        if !self.q.iter().chain(self.qd.iter()).all(|x| x.is_finite()) {
            return Err(PlantError::Diverged { t: self.time });
        }
        self.max_loop_residual = self.max_loop_residual.max(self.loop_residual_norm());
        Ok(())
    }

    /// Gauss–Newton on `f_c(q) = 0` (≤ 5 iterations), then `q̇ ← q̇ − J̄_c J_c q̇`.
    fn project(&mut self) -> Result<(), PlantError> {
        let singular = PlantError::Singular { t: self.time };
        let mut jc = SMatrix::<f64, NC, NQ>::zeros();
        for _ in 0..5 {
            let mut r = SVector::<f64, NC>::zeros();
            self.model.loop_residual(&self.q, &mut r);
            if r.norm() < 1e-13 {
                break;
            }
            self.model.constraint_jacobian(&self.q, &mut jc);
            let jjt = (jc * jc.transpose())
                .try_inverse()
                .ok_or(singular.clone())?;
            self.q -= jc.transpose() * (jjt * r);
        }
        let mut m = SMatrix::<f64, NQ, NQ>::zeros();
        self.model.mass_matrix(&self.q, &mut m);
        self.model.constraint_jacobian(&self.q, &mut jc);
        let m_inv = m.try_inverse().ok_or(singular.clone())?;
        let lambda_inv = jc * m_inv * jc.transpose();
        let lambda = lambda_inv.try_inverse().ok_or(singular)?;
        self.qd -= m_inv * jc.transpose() * (lambda * (jc * self.qd));
        Ok(())
    }
}

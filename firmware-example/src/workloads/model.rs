//! The generated Scorpio dynamics alone: every model term the controllers evaluate per state
//! (mass matrix, bias, loop-closure Jacobian and bias, both task frames' kinematics).

use super::{StepReport, Workload};
use crate::real::Real;
use hmpc_core::model::{FrameKinematics, RobotModel};
use hmpc_core::models::ScorpioReduced;
use hmpc_core::scalar::Scalar;
use nalgebra::{SMatrix, SVector};

const NQ: usize = ScorpioReduced::NQ;
const NC: usize = ScorpioReduced::NC;
/// Configurations evaluated.
const STEPS: usize = 16;

/// Buffers of one evaluation of all model terms.
pub struct ModelTerms {
    q: SVector<Real, NQ>,
    qd: SVector<Real, NQ>,
    mass: SMatrix<Real, NQ, NQ>,
    bias: SVector<Real, NQ>,
    constraint_jacobian: SMatrix<Real, NC, NQ>,
    constraint_bias: SVector<Real, NC>,
    elbow: FrameKinematics<Real, NQ>,
    wrist: FrameKinematics<Real, NQ>,
}

impl ModelTerms {
    /// Zeroed buffers.
    pub fn new() -> Self {
        Self {
            q: SVector::zeros(),
            qd: SVector::zeros(),
            mass: SMatrix::zeros(),
            bias: SVector::zeros(),
            constraint_jacobian: SMatrix::zeros(),
            constraint_bias: SVector::zeros(),
            elbow: FrameKinematics::zeros(),
            wrist: FrameKinematics::zeros(),
        }
    }

    fn all_finite(&self) -> bool {
        let finite = |x: &Real| x.is_finite();
        self.mass.iter().all(finite)
            && self.bias.iter().all(finite)
            && self.constraint_jacobian.iter().all(finite)
            && self.constraint_bias.iter().all(finite)
            && self.elbow.jacobian.iter().all(finite)
            && self.wrist.jacobian.iter().all(finite)
    }
}

impl Workload for ModelTerms {
    const NAME: &'static str = "model";

    fn steps(&self) -> usize {
        STEPS
    }

    /// Configuration `k`: the paper's initial one moved along a deterministic sweep
    /// (the loop residual need not vanish for these terms), with a joint velocity.
    fn prepare(&mut self, k: usize) -> bool {
        let phase = k as f64 * 0.37;
        for (j, (q, qd)) in self.q.iter_mut().zip(self.qd.iter_mut()).enumerate() {
            // `Real`'s own sin/cos: f64 `libm` would add its range reduction to the f32 build.
            let (sin, cos) = Real::from_f64(phase + j as f64).sin_cos();
            *q = Real::from_f64(ScorpioReduced::PAPER_INITIAL[j]) + Real::from_f64(0.2) * sin;
            *qd = Real::from_f64(0.5) * cos;
        }
        true
    }

    fn step(&mut self, _k: usize) -> StepReport {
        let model = ScorpioReduced;
        model.mass_matrix(&self.q, &mut self.mass);
        model.bias(&self.q, &self.qd, &mut self.bias);
        model.constraint_jacobian(&self.q, &mut self.constraint_jacobian);
        model.constraint_bias(&self.q, &self.qd, &mut self.constraint_bias);
        let frames = model
            .frame_kinematics(ScorpioReduced::ELBOW, &self.q, &self.qd, &mut self.elbow)
            .and_then(|()| {
                model.frame_kinematics(ScorpioReduced::WRIST, &self.q, &self.qd, &mut self.wrist)
            });
        let ok = frames.is_ok() && self.all_finite();
        StepReport {
            status: if frames.is_err() {
                "model_error"
            } else if ok {
                "finite"
            } else {
                "non_finite"
            },
            iterations: 0,
            ok,
        }
    }
}

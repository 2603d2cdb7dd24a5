//! Constrained dynamics (1)–(5) against an independent reference, the plant's KKT system
//! `[M J_cᵀ; J_c 0] [q̈; F_c] = [Uᵀ Γ − b; −J̇_c q̇]` solved by dense LU, on hand-written
//! planar closed chains. Also the projector identities and the rank-deficiency status.

use hmpc::plant::{constrained_acceleration, joint_torque, Plant, PlantSettings};
use hmpc_core::constrained::{ConstrainedDynamics, ConstrainedError, ConstrainedSettings};
use hmpc_core::model::{FrameKinematics, ModelError, RobotModel};
use hmpc_core::scalar::Scalar;
use hmpc_core::task::{Axis, Task, TaskReference, TaskSet};
use hmpc_core::wbc::{Wbc, WbcSettings};
use hmpc_tests::planar::{four_bar, four_bar_closed, six_bar, six_bar_closed, FourBar, Planar};
use nalgebra::{DVector, SMatrix, SVector, Vector3};

/// Reference q̈ and F_c: the plant's own KKT solve (dense LU, no Baumgarte term).
fn kkt_reference<const NQ: usize, const NA: usize, const NC: usize>(
    model: &Planar<NQ, NA, NC>,
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
    gamma: &SVector<f64, NA>,
) -> (DVector<f64>, DVector<f64>) {
    let tau = joint_torque::<Planar<NQ, NA, NC>, NQ, NA, NC>(gamma);
    let (qdd, fc) =
        constrained_acceleration::<Planar<NQ, NA, NC>, NQ, NA, NC>(model, q, qd, &tau, 0.0)
            .expect("KKT singular");
    (
        DVector::from_column_slice(qdd.as_slice()),
        DVector::from_column_slice(fc.as_slice()),
    )
}

fn check_against_kkt<const NQ: usize, const NA: usize, const NC: usize>(
    model: &Planar<NQ, NA, NC>,
    q: SVector<f64, NQ>,
    qd: SVector<f64, NQ>,
    gamma: SVector<f64, NA>,
) {
    let mut ws = ConstrainedDynamics::<f64, NQ, NA, NC>::new();
    ws.update(model, &q, &qd, &ConstrainedSettings::default())
        .unwrap();
    let mut qdd = SVector::zeros();
    let mut fc = SVector::zeros();
    ws.forward_dynamics(&gamma, &mut qdd, &mut fc).unwrap();
    let (qdd_ref, fc_ref) = kkt_reference(model, &q, &qd, &gamma);
    let scale_a = 1.0 + qdd_ref.amax();
    let scale_f = 1.0 + fc_ref.amax();
    assert!(
        (DVector::from_column_slice(qdd.as_slice()) - &qdd_ref).amax() < 1e-10 * scale_a,
        "q̈ {qdd} vs {qdd_ref}"
    );
    assert!(
        (DVector::from_column_slice(fc.as_slice()) - &fc_ref).amax() < 1e-10 * scale_f,
        "F_c {fc} vs {fc_ref}"
    );
    // (3) directly: F_c = J̄_cᵀ (UᵀΓ − b) + Λ_c J̇_c q̇.
    let mut tau = SVector::zeros();
    ws.actuated_torque(&gamma, &mut tau);
    let fc3 = ws.jc_bar.transpose() * (tau - ws.bias) + ws.constraint_inertia * ws.constraint_bias;
    assert!((fc3 - fc).amax() < 1e-10 * scale_f);
    // (4): M q̈ + b_c = N_cᵀ Uᵀ Γ.
    let lhs = ws.mass * qdd + ws.constrained_bias;
    let rhs = ws.null_space.transpose() * tau;
    assert!((lhs - rhs).amax() < 1e-9 * (1.0 + rhs.amax()));
    // Identities: J_c N_c = 0, N_c² = N_c, N_c M⁻¹ = M⁻¹ N_cᵀ, closure at acceleration level.
    let nc = ws.null_space;
    assert!((ws.constraint_jacobian * nc).amax() < 1e-12);
    assert!((nc * nc - nc).amax() < 1e-12);
    assert!((nc * ws.mass_inverse - ws.mass_inverse * nc.transpose()).amax() < 1e-12);
    assert!((ws.constrained_inverse_inertia - nc * ws.mass_inverse).amax() < 1e-12);
    assert!((ws.constraint_jacobian * qdd + ws.constraint_bias).amax() < 1e-9 * scale_a);
}

#[test]
fn four_bar_matches_kkt_reference() {
    let model = four_bar();
    for (crank, rate, torque) in [(0.3, 0.0, 0.0), (1.1, 2.0, 1.5), (-0.7, -3.0, -4.0)] {
        let q = four_bar_closed(crank);
        // A loop-consistent velocity: null space of J_c, scaled so the crank turns at `rate`.
        let mut jc = SMatrix::<f64, 2, 3>::zeros();
        model.constraint_jacobian(&q, &mut jc);
        let n = jc.row(0).transpose().cross(&jc.row(1).transpose());
        let qd = n * (rate / n[0]);
        check_against_kkt(
            &model,
            q,
            if rate == 0.0 { SVector::zeros() } else { qd },
            SVector::from([torque]),
        );
    }
}

#[test]
fn six_bar_matches_kkt_reference_off_manifold_too() {
    let model = six_bar();
    let q = six_bar_closed([0.9, -0.6, -0.8, -0.9, -1.0]);
    let qd = SVector::from([0.5, -1.0, 0.7, 0.2, -0.3]);
    check_against_kkt(&model, q, qd, SVector::from([2.0, -1.0, 0.5]));
    // Formulas (1)–(5) hold at any state, not only on the constraint manifold.
    let q_off = q + SVector::from([0.01, -0.02, 0.0, 0.015, 0.0]);
    check_against_kkt(&model, q_off, qd, SVector::from([-3.0, 0.3, 1.0]));
}

#[test]
fn f32_agrees_with_f64() {
    let model = six_bar();
    let q = six_bar_closed([0.9, -0.6, -0.8, -0.9, -1.0]);
    let qd = SVector::from([0.5, -1.0, 0.7, 0.2, -0.3]);
    let gamma = SVector::from([2.0, -1.0, 0.5]);
    let mut ws64 = ConstrainedDynamics::<f64, 5, 3, 2>::new();
    ws64.update(&model, &q, &qd, &ConstrainedSettings::default())
        .unwrap();
    let (mut a64, mut f64_) = (SVector::zeros(), SVector::zeros());
    ws64.forward_dynamics(&gamma, &mut a64, &mut f64_).unwrap();
    let mut ws32 = ConstrainedDynamics::<f32, 5, 3, 2>::new();
    ws32.update(
        &model,
        &q.cast(),
        &qd.cast(),
        &ConstrainedSettings::default(),
    )
    .unwrap();
    let (mut a32, mut f32_) = (SVector::<f32, 5>::zeros(), SVector::<f32, 2>::zeros());
    ws32.forward_dynamics(&gamma.cast(), &mut a32, &mut f32_)
        .unwrap();
    assert!(
        (a32.cast::<f64>() - a64).amax() < 1e-3 * (1.0 + a64.amax()),
        "{a32} vs {a64}"
    );
    assert!(
        (f32_.cast::<f64>() - f64_).amax() < 1e-3 * (1.0 + f64_.amax()),
        "{f32_} vs {f64_}"
    );
}

#[test]
fn rank_deficient_constraint_is_a_status_not_nan() {
    // Stretched straight along x: the tip Jacobian's x row vanishes, J_c M⁻¹ J_cᵀ is singular.
    let model = four_bar();
    let q = SVector::from([0.0, 0.0, 0.0]);
    let mut ws = ConstrainedDynamics::<f64, 3, 1, 2>::new();
    let err = ws
        .update(
            &model,
            &q,
            &SVector::zeros(),
            &ConstrainedSettings::default(),
        )
        .unwrap_err();
    assert!(
        matches!(err, ConstrainedError::ConstraintRankDeficient(_)),
        "{err:?}"
    );
    // With damping the same state gives finite numbers.
    let damped = ConstrainedSettings {
        constraint_damping: 1e-6,
        ..Default::default()
    };
    ws.update(&model, &q, &SVector::zeros(), &damped).unwrap();
    let (mut a, mut f) = (SVector::zeros(), SVector::zeros());
    ws.forward_dynamics(&SVector::from([1.0]), &mut a, &mut f)
        .unwrap();
    assert!(a.iter().chain(f.iter()).all(|x| x.is_finite()));
    // Non-finite input is rejected.
    let nan = SVector::from([f64::NAN, 0.0, 0.0]);
    assert_eq!(
        ws.update(
            &model,
            &nan,
            &SVector::zeros(),
            &ConstrainedSettings::default()
        ),
        Err(ConstrainedError::NonFiniteInput)
    );
}

#[test]
fn planar_test_model_kinematics_match_finite_differences() {
    // The test robot itself must be right: J_c and J̇_c q̇ against central differences.
    let model = six_bar();
    let q = six_bar_closed([0.9, -0.6, -0.8, -0.9, -1.0]);
    let qd = SVector::from([0.5, -1.0, 0.7, 0.2, -0.3]);
    let h = 1e-6;
    let mut jc = SMatrix::<f64, 2, 5>::zeros();
    model.constraint_jacobian(&q, &mut jc);
    for j in 0..5 {
        let mut dq = SVector::<f64, 5>::zeros();
        dq[j] = h;
        let (mut rp, mut rm) = (SVector::<f64, 2>::zeros(), SVector::<f64, 2>::zeros());
        model.loop_residual(&(q + dq), &mut rp);
        model.loop_residual(&(q - dq), &mut rm);
        assert!(((rp - rm) / (2.0 * h) - jc.column(j)).amax() < 1e-8);
    }
    let (mut jp, mut jm) = (SMatrix::<f64, 2, 5>::zeros(), SMatrix::<f64, 2, 5>::zeros());
    model.constraint_jacobian(&(q + qd * h), &mut jp);
    model.constraint_jacobian(&(q - qd * h), &mut jm);
    let jdot_qd = (jp - jm) / (2.0 * h) * qd;
    let mut bias = SVector::<f64, 2>::zeros();
    model.constraint_bias(&q, &qd, &mut bias);
    assert!((jdot_qd - bias).amax() < 1e-7, "{jdot_qd} vs {bias}");
}

#[test]
fn constraint_force_from_3_equals_the_plants_along_a_controlled_run() {
    // Closed-loop WBC on the six-bar; at every control sample the force of (3) at the plant's
    // state must match what the plant applies (its KKT solve, including the small Baumgarte term).
    let model = six_bar();
    let q0 = six_bar_closed([0.9, -0.6, -0.8, -0.9, -1.0]);
    let mut plant = Plant::new(
        model.clone(),
        q0,
        SVector::zeros(),
        PlantSettings::default(),
    )
    .unwrap();
    let mut tasks = TaskSet::<f64, 2>::new();
    tasks
        .push(Task::new("p", 2, &[Axis::X, Axis::Z], &[40.0, 40.0], &[2.0, 2.0]).unwrap())
        .unwrap();
    tasks
        .push(Task::new("base", 0, &[Axis::X], &[40.0], &[2.0]).unwrap())
        .unwrap();
    let p0 = model.frame_position(2, &q0).unwrap();
    let e0 = model.frame_position(0, &q0).unwrap();
    let mut wbc = Wbc::<f64, 5, 3, 2, 2>::new();
    let mut worst: f64 = 0.0;
    // 0.3 s: further on, this chain reaches a configuration where its passive joints make
    // the WBC ill-conditioned (the actuators lose authority), which is not what this test is about.
    for i in 0..30 {
        let target = Vector3::new(p0[0] + 0.002 * i as f64, p0[2] - 0.001 * i as f64, 0.0);
        let refs = [
            TaskReference::at_rest(target),
            TaskReference::at_rest(Vector3::new(e0[0], 0.0, 0.0)),
        ];
        let gamma = *wbc
            .compute(
                &model,
                &tasks,
                &refs,
                plant.q(),
                plant.qd(),
                &WbcSettings::default(),
            )
            .unwrap();
        let plant_force = plant.constraint_force(&gamma).unwrap();
        let scale = 1.0 + plant_force.amax();
        worst = worst.max((plant_force - wbc.constraint_force).amax() / scale);
        plant.advance(&gamma, 0.01).unwrap();
    }
    println!("max relative |F_c(3) - F_c(plant)| = {worst:.2e}");
    assert!(worst < 1e-6, "{worst}");
}

/// Which output of [`Poisoned`] is NaN.
#[derive(Clone, Copy, Debug)]
enum Poison {
    Mass,
    Bias,
    ConstraintJacobian,
    ConstraintBias,
}

/// The four-bar with one of its outputs NaN at every state (a model evaluated outside its
/// domain, or a generated model's bug), the rest its own.
struct Poisoned {
    model: FourBar,
    poison: Poison,
}

impl RobotModel<3, 1, 2> for Poisoned {
    const NAME: &'static str = "poisoned-four-bar";
    const JOINT_NAMES: [&'static str; 3] = <FourBar as RobotModel<3, 1, 2>>::JOINT_NAMES;
    const ACTUATED: [usize; 1] = <FourBar as RobotModel<3, 1, 2>>::ACTUATED;
    const TASK_FRAMES: &'static [&'static str] = <FourBar as RobotModel<3, 1, 2>>::TASK_FRAMES;

    fn mass_matrix<S: Scalar>(&self, q: &SVector<S, 3>, mass: &mut SMatrix<S, 3, 3>) {
        self.model.mass_matrix(q, mass);
        if let Poison::Mass = self.poison {
            mass[(1, 2)] = S::from_f64(f64::NAN);
        }
    }
    fn bias<S: Scalar>(&self, q: &SVector<S, 3>, qd: &SVector<S, 3>, bias: &mut SVector<S, 3>) {
        self.model.bias(q, qd, bias);
        if let Poison::Bias = self.poison {
            bias[1] = S::from_f64(f64::NAN);
        }
    }
    fn inverse_dynamics<S: Scalar>(
        &self,
        q: &SVector<S, 3>,
        qd: &SVector<S, 3>,
        qdd: &SVector<S, 3>,
        tau: &mut SVector<S, 3>,
    ) {
        self.model.inverse_dynamics(q, qd, qdd, tau);
    }
    fn potential_energy<S: Scalar>(&self, q: &SVector<S, 3>) -> S {
        self.model.potential_energy(q)
    }
    fn loop_residual<S: Scalar>(&self, q: &SVector<S, 3>, residual: &mut SVector<S, 2>) {
        self.model.loop_residual(q, residual);
    }
    fn constraint_jacobian<S: Scalar>(&self, q: &SVector<S, 3>, jacobian: &mut SMatrix<S, 2, 3>) {
        self.model.constraint_jacobian(q, jacobian);
        if let Poison::ConstraintJacobian = self.poison {
            jacobian[(0, 1)] = S::from_f64(f64::NAN);
        }
    }
    fn constraint_bias<S: Scalar>(
        &self,
        q: &SVector<S, 3>,
        qd: &SVector<S, 3>,
        bias: &mut SVector<S, 2>,
    ) {
        self.model.constraint_bias(q, qd, bias);
        if let Poison::ConstraintBias = self.poison {
            bias[1] = S::from_f64(f64::NAN);
        }
    }
    fn frame_position<S: Scalar>(
        &self,
        frame: usize,
        q: &SVector<S, 3>,
    ) -> Result<Vector3<S>, ModelError> {
        self.model.frame_position(frame, q)
    }
    fn frame_kinematics<S: Scalar>(
        &self,
        frame: usize,
        q: &SVector<S, 3>,
        qd: &SVector<S, 3>,
        out: &mut FrameKinematics<S, 3>,
    ) -> Result<(), ModelError> {
        self.model.frame_kinematics(frame, q, qd, out)
    }
}

/// Each of the four model outputs alone, NaN, is refused as such (not factored into NaN
/// accelerations, nor misreported as a singular matrix), and each setting alone, negative.
#[test]
fn a_non_finite_model_output_or_a_negative_setting_is_refused() {
    let q = four_bar_closed(0.3);
    let qd = SVector::from([0.2, -0.1, 0.3]);
    let mut ws = ConstrainedDynamics::<f64, 3, 1, 2>::new();
    let settings = ConstrainedSettings::default();
    // The clean model at that state is fine: the refusals below are the poison's.
    ws.update(&four_bar(), &q, &qd, &settings).unwrap();
    for poison in [
        Poison::Mass,
        Poison::Bias,
        Poison::ConstraintJacobian,
        Poison::ConstraintBias,
    ] {
        let model = Poisoned {
            model: four_bar(),
            poison,
        };
        assert_eq!(
            ws.update(&model, &q, &qd, &settings),
            Err(ConstrainedError::NonFiniteModelOutput),
            "{poison:?}"
        );
    }
    for bad in [
        ConstrainedSettings {
            constraint_damping: -1e-9,
            ..settings
        },
        ConstrainedSettings {
            relative_tolerance: -1e-9,
            ..settings
        },
        ConstrainedSettings {
            constraint_damping: f64::NAN,
            ..settings
        },
    ] {
        assert_eq!(
            ws.update(&four_bar(), &q, &qd, &bad),
            Err(ConstrainedError::BadSettings),
            "{bad:?}"
        );
    }
}

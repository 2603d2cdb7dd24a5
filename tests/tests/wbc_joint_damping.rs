//! The WBC's null-space joint damping (`WbcSettings::joint_damping`) on the Panda: the top
//! task's acceleration is the same with and without it, the torque it adds takes power out of
//! the self-motion, and a bad setting is refused.

use hmpc_core::model::{FrameKinematics, RobotModel};
use hmpc_core::models::Panda;
use hmpc_core::task::{Axis, Task, TaskReference, TaskSet};
use hmpc_core::wbc::{Wbc, WbcError, WbcSettings};
use nalgebra::{SVector, Vector3};

fn tasks() -> TaskSet<f64, 2> {
    let mut set = TaskSet::new();
    let xyz = [Axis::X, Axis::Y, Axis::Z];
    set.push(Task::new("ee", Panda::EE, &xyz, &[200.0; 3], &[28.0; 3]).unwrap())
        .unwrap();
    set.push(Task::new("elbow", Panda::ELBOW, &xyz[..2], &[40.0; 2], &[2.0; 2]).unwrap())
        .unwrap();
    set
}

/// The top task's acceleration `J q̈ + J̇ q̇` under `settings`, and the torque.
fn run(
    settings: &WbcSettings<f64>,
    q: &SVector<f64, 7>,
    qd: &SVector<f64, 7>,
) -> (Vector3<f64>, SVector<f64, 7>) {
    let refs = [
        TaskReference::at_rest(SVector::from([0.35, 0.02, 0.45])),
        TaskReference::at_rest(SVector::from([-0.2, 0.1, 0.0])),
    ];
    let mut wbc = Wbc::<f64, 7, 7, 0, 2>::new();
    let gamma = *wbc
        .compute(&Panda, &tasks(), &refs, q, qd, settings)
        .unwrap();
    let mut kin = FrameKinematics::<f64, 7>::zeros();
    Panda.frame_kinematics(Panda::EE, q, qd, &mut kin).unwrap();
    (kin.jacobian * wbc.acceleration + kin.bias, gamma)
}

#[test]
fn joint_damping_leaves_the_top_task_and_takes_power_out_of_the_self_motion() {
    let q = SVector::from(Panda::READY) + SVector::from([0.1, -0.05, 0.2, 0.1, -0.3, 0.2, 0.1]);
    let qd = SVector::from([0.3, -0.2, 0.8, 0.1, -1.5, 0.4, 2.0]);
    let plain = WbcSettings::<f64>::default();
    let damped = WbcSettings {
        joint_damping: 10.0,
        ..plain
    };
    let (a_plain, g_plain) = run(&plain, &q, &qd);
    let (a_damped, g_damped) = run(&damped, &q, &qd);
    let change = (a_damped - a_plain).norm() / (1.0 + a_plain.norm());
    assert!(change < 1e-9, "top task's acceleration moved by {change:e}");
    let added = g_damped - g_plain;
    assert!(added.norm() > 1e-3, "no damping torque: {added}");
    // All joints are actuated: the added torque's power on the current velocity.
    let power = added.dot(&qd);
    assert!(
        power < 0.0,
        "the damping torque does work {power} on the motion"
    );
}

#[test]
fn a_negative_or_non_finite_joint_damping_is_refused() {
    let q = SVector::from(Panda::READY);
    let refs = [TaskReference::at_rest(SVector::zeros()); 2];
    let mut wbc = Wbc::<f64, 7, 7, 0, 2>::new();
    for bad in [-1.0, f64::NAN, f64::INFINITY] {
        let settings = WbcSettings {
            joint_damping: bad,
            ..WbcSettings::default()
        };
        let r = wbc.compute(&Panda, &tasks(), &refs, &q, &SVector::zeros(), &settings);
        assert_eq!(r.err(), Some(WbcError::BadSettings), "{bad}");
    }
}

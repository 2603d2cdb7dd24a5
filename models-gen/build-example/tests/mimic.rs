//! A URDF `<mimic>` becomes a holonomic constraint row `q_f − k q_l − c = 0`
//! (`Gripper::MIMIC_FINGER_RIGHT`), the same kind of row as a loop closure: residual,
//! Jacobian `e_f − k e_l`, and `J̇_c q̇ = 0`. The constrained forward dynamics of the core then
//! keeps the right finger on its linkage.

use hmpc_build_example::gripper::Gripper;
use hmpc_core::model::RobotModel;
use hmpc_core::nalgebra::{SMatrix, SVector};

#[test]
fn mimic_is_a_constraint_row() {
    assert_eq!(
        Gripper::JOINT_NAMES,
        ["wrist", "finger_left", "finger_right"]
    );
    assert_eq!(Gripper::NC, 1);
    assert_eq!(Gripper::MIMIC_FINGER_RIGHT, 0);
    assert_eq!(Gripper::ACTUATED, [0, 1]);
    let q = SVector::<f64, 3>::new(0.4, 0.03, 0.021);
    let mut residual = SVector::<f64, 1>::zeros();
    Gripper.loop_residual(&q, &mut residual);
    assert!((residual[0] - (0.021 - (0.5 * 0.03 + 0.01))).abs() < 1e-16);
    let mut jc = SMatrix::<f64, 1, 3>::zeros();
    Gripper.constraint_jacobian(&q, &mut jc);
    assert_eq!(jc, SMatrix::<f64, 1, 3>::new(0.0, -0.5, 1.0));
    let mut jdot = SVector::<f64, 1>::from_element(1.0);
    Gripper.constraint_bias(&q, &SVector::<f64, 3>::from([1.0, 2.0, 3.0]), &mut jdot);
    assert_eq!(jdot[0], 0.0);
    // The named configuration satisfies the linkage.
    Gripper.loop_residual(&SVector::from(Gripper::HALF_OPEN), &mut residual);
    assert!(residual[0].abs() < 1e-16);
}

#[test]
fn fingers_slide_along_their_axes() {
    // The left finger's tip moves along +y of the hand, which the wrist turns about z.
    let mut fk = hmpc_core::model::FrameKinematics::<f64, 3>::zeros();
    let q = SVector::<f64, 3>::new(0.5, 0.02, 0.02);
    Gripper
        .frame_kinematics(Gripper::LEFT_TIP, &q, &SVector::zeros(), &mut fk)
        .unwrap();
    let (s, c) = 0.5f64.sin_cos();
    let column = fk.jacobian.column(1);
    assert!((column[0] + s).abs() < 1e-15 && (column[1] - c).abs() < 1e-15);
    assert_eq!(column[2], 0.0);
    assert_eq!(
        fk.jacobian.column(2).amax(),
        0.0,
        "the right finger does not move the left"
    );
    // Gravity pulls neither finger along its horizontal axis.
    let mut b = SVector::<f64, 3>::zeros();
    Gripper.bias(&q, &SVector::zeros(), &mut b);
    assert!(b[1].abs() < 1e-15 && b[2].abs() < 1e-15, "{b}");
}

#[test]
fn constrained_dynamics_keeps_the_linkage() {
    use hmpc_core::constrained::{ConstrainedDynamics, ConstrainedSettings};
    let mut dynamics = ConstrainedDynamics::<f64, 3, 2, 1>::new();
    let q = SVector::<f64, 3>::from(Gripper::HALF_OPEN);
    let qd = SVector::<f64, 3>::from([0.7, 0.05, 0.025]); // on the linkage: 0.5 · 0.05
    dynamics
        .update(&Gripper, &q, &qd, &ConstrainedSettings::default())
        .unwrap();
    let (mut qdd, mut force) = (SVector::<f64, 3>::zeros(), SVector::<f64, 1>::zeros());
    dynamics
        .forward_dynamics(&SVector::from([0.2, 1.5]), &mut qdd, &mut force)
        .unwrap();
    // J_c q̈ + J̇_c q̇ = 0 with J̇_c q̇ = 0: the right finger accelerates at half the left's.
    assert!((qdd[2] - 0.5 * qdd[1]).abs() < 1e-12, "{qdd}");
    assert!(qdd[1].abs() > 1.0, "the pushed finger moves: {qdd}");
}

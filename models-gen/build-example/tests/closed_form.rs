//! The generated cart-pole (prismatic + revolute) against its closed form. With the cart at `x`
//! and the pole at `θ` about y (θ = 0 upright), the pole's centre of mass is at
//! `(x + l sin θ, 0, l cos θ)`, so
//!
//! ```text
//! M = [ m_c + m_p        m_p l cos θ     ]     b = [ −m_p l sin θ θ̇² ]
//!     [ m_p l cos θ      m_p l² + I_yy   ]         [ −m_p g l sin θ   ]
//! ```
//!
//! and the tip at height L has position `(x + L sin θ, 0, L cos θ)`, Jacobian columns
//! `(1, 0, 0)` (the prismatic joint: its axis) and `(L cos θ, 0, −L sin θ)`.

use hmpc_build_example::cart_pole::CartPole;
use hmpc_core::model::{FrameKinematics, RobotModel};
use hmpc_core::nalgebra::{Matrix2, Matrix3x2, SMatrix, SVector, Vector2, Vector3};

const CART: f64 = 2.0;
const POLE: f64 = 0.5;
const COM: f64 = 0.3;
const IYY: f64 = 0.004;
const TIP: f64 = 0.6;
const G: f64 = 9.81;

fn states() -> impl Iterator<Item = (Vector2<f64>, Vector2<f64>, Vector2<f64>)> {
    (0..12).map(|k| {
        let t = k as f64;
        (
            Vector2::new(0.3 * (0.7 * t).sin(), 2.9 * (1.3 * t).cos()),
            Vector2::new(1.5 * (0.4 * t).cos(), -2.0 * (0.9 * t).sin()),
            Vector2::new(0.8 * t.sin(), 1.1 * (2.1 * t).cos()),
        )
    })
}

#[test]
fn mass_matrix_bias_and_inverse_dynamics_match_the_closed_form() {
    let mut worst = 0.0f64;
    for (q, qd, qdd) in states() {
        let (s, c) = q[1].sin_cos();
        let m_want = Matrix2::new(
            CART + POLE,
            POLE * COM * c,
            POLE * COM * c,
            POLE * COM * COM + IYY,
        );
        let b_want = Vector2::new(-POLE * COM * s * qd[1] * qd[1], -POLE * G * COM * s);
        let mut m = SMatrix::<f64, 2, 2>::zeros();
        CartPole.mass_matrix(&q, &mut m);
        let mut b = SVector::<f64, 2>::zeros();
        CartPole.bias(&q, &qd, &mut b);
        let mut tau = SVector::<f64, 2>::zeros();
        CartPole.inverse_dynamics(&q, &qd, &qdd, &mut tau);
        let energy = POLE * G * COM * c;
        worst = worst
            .max((m - m_want).amax())
            .max((b - b_want).amax())
            .max((tau - (m_want * qdd + b_want)).amax())
            .max((CartPole.potential_energy(&q) - energy).abs());
        // The prismatic joint's own column and row: cart + pole mass, coupling m_p l cos θ.
        assert!((m[(0, 0)] - (CART + POLE)).abs() < 1e-14);
    }
    println!("cart-pole vs closed form: {worst:.1e}");
    assert!(worst < 1e-13, "{worst:e}");
}

#[test]
fn tip_position_jacobian_and_bias_match_the_closed_form() {
    let mut worst = 0.0f64;
    for (q, qd, _) in states() {
        let (s, c) = q[1].sin_cos();
        let mut fk = FrameKinematics::<f64, 2>::zeros();
        CartPole
            .frame_kinematics(CartPole::TIP, &q, &qd, &mut fk)
            .unwrap();
        let position = Vector3::new(q[0] + TIP * s, 0.0, TIP * c);
        let jacobian = Matrix3x2::new(1.0, TIP * c, 0.0, 0.0, 0.0, -TIP * s);
        let w2 = qd[1] * qd[1];
        let bias = Vector3::new(-TIP * s * w2, 0.0, -TIP * c * w2);
        worst = worst
            .max((fk.position - position).amax())
            .max((fk.jacobian - jacobian).amax())
            .max((fk.bias - bias).amax());
    }
    println!("cart-pole tip vs closed form: {worst:.1e}");
    assert!(worst < 1e-14, "{worst:e}");
}

#[test]
fn generated_constants_describe_the_robot() {
    assert_eq!(CartPole::JOINT_NAMES, ["cart_slide", "pole_hinge"]);
    assert_eq!(CartPole::ACTUATED, [0]);
    assert_eq!(CartPole::NC, 0);
    assert_eq!(CartPole::CONFIGURATIONS, [("upright", [0.0, 0.0])]);
    // Limits: the rail's from its <limit>, none on the continuous hinge.
    assert_eq!(CartPole::EFFORT_LIMITS, [50.0]);
    assert_eq!(CartPole::VELOCITY_LIMITS, [3.0, f64::INFINITY]);
    assert_eq!(
        CartPole::POSITION_LIMITS,
        [[-2.0, 2.0], [f64::NEG_INFINITY, f64::INFINITY]]
    );
    // f32 evaluates the same code.
    let q = SVector::<f32, 2>::new(0.1, 0.4);
    let mut m = SMatrix::<f32, 2, 2>::zeros();
    CartPole.mass_matrix(&q, &mut m);
    assert!((m[(0, 1)] - (POLE * COM * 0.4f64.cos()) as f32).abs() < 1e-6);
}

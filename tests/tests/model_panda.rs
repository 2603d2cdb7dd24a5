//! The generated Panda against an independent rigid-body library: pinocchio's values for the
//! same URDF (fingers locked at 0.04 m), stored in `tests/data/panda_pinocchio.json` by
//! `scripts/panda-reference.py`. M (CRBA), b (RNEA at q̈ = 0), τ (RNEA), the gravity torques,
//! both energies and the two task points' positions, Jacobians and `J̇ q̇`, case by case.

use hmpc_core::model::{FrameKinematics, RobotModel};
use hmpc_core::models::Panda;
use nalgebra::{SMatrix, SVector, Vector3};
use serde_json::Value;

const N: usize = 7;

fn reference() -> Value {
    let text = include_str!("../data/panda_pinocchio.json");
    serde_json::from_str(text).expect("reference JSON")
}

fn vector<const R: usize>(v: &Value) -> SVector<f64, R> {
    let a = v.as_array().expect("array");
    assert_eq!(a.len(), R);
    SVector::from_fn(|i, _| a[i].as_f64().expect("number"))
}

fn matrix<const R: usize, const C: usize>(v: &Value) -> SMatrix<f64, R, C> {
    let rows = v.as_array().expect("rows");
    assert_eq!(rows.len(), R);
    SMatrix::from_fn(|r, c| rows[r][c].as_f64().expect("number"))
}

/// `|a − b|∞ / max(|b|∞, 1e-3)`: relative to the quantity's size, with a floor for ones that
/// vanish at the case (the bias at rest).
fn rel<const R: usize, const C: usize>(a: &SMatrix<f64, R, C>, b: &SMatrix<f64, R, C>) -> f64 {
    (a - b).amax() / b.amax().max(1e-3)
}

#[test]
fn panda_names_its_joints_and_frames_like_the_urdf() {
    let r = reference();
    let names: Vec<&str> = r["joint_names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(Panda::JOINT_NAMES.to_vec(), names);
    assert_eq!(Panda::ACTUATED, [0, 1, 2, 3, 4, 5, 6]);
    assert_eq!(Panda::TASK_FRAMES, ["ee", "elbow"]);
    assert_eq!(Panda::CONFIGURATIONS[0].0, "ready");
    // The URDF's limits (Franka's published ones, models/panda/README.md).
    assert_eq!(
        Panda::EFFORT_LIMITS,
        [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]
    );
    assert_eq!(
        Panda::VELOCITY_LIMITS,
        [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]
    );
    assert_eq!(Panda::POSITION_LIMITS[3], [-3.0718, -0.0698]);
    assert_eq!(Panda::POSITION_LIMITS[5], [-0.0175, 3.7525]);
}

#[test]
fn panda_matches_pinocchio() {
    let r = reference();
    let cases = r["cases"].as_array().expect("cases");
    assert_eq!(cases.len(), 5);
    let mut worst = [0.0f64; 7];
    for case in cases {
        let name = case["name"].as_str().unwrap();
        let q = vector::<N>(&case["q"]);
        let qd = vector::<N>(&case["qd"]);
        let qdd = vector::<N>(&case["qdd"]);
        if name == "ready" {
            assert_eq!(q, SVector::from(Panda::READY));
        }

        let mut mass = SMatrix::<f64, N, N>::zeros();
        Panda.mass_matrix(&q, &mut mass);
        let mut bias = SVector::<f64, N>::zeros();
        Panda.bias(&q, &qd, &mut bias);
        let mut gravity = SVector::<f64, N>::zeros();
        Panda.bias(&q, &SVector::zeros(), &mut gravity);
        let mut tau = SVector::<f64, N>::zeros();
        Panda.inverse_dynamics(&q, &qd, &qdd, &mut tau);
        let kinetic = 0.5 * (qd.transpose() * mass * qd)[0];

        let errors = [
            rel(&mass, &matrix::<N, N>(&case["mass_matrix"])),
            rel(&bias, &vector::<N>(&case["bias"]))
                .max(rel(&gravity, &vector::<N>(&case["gravity"]))),
            rel(&tau, &vector::<N>(&case["tau"])),
            ((kinetic - case["kinetic_energy"].as_f64().unwrap()).abs() / kinetic.max(1e-3)).max(
                (Panda.potential_energy(&q) - case["potential_energy"].as_f64().unwrap()).abs()
                    / 100.0,
            ),
        ];
        let mut task = [0.0f64; 3];
        for (frame, frame_name) in Panda::TASK_FRAMES.iter().enumerate() {
            let want = &case["tasks"][frame_name];
            let mut fk = FrameKinematics::<f64, N>::zeros();
            Panda.frame_kinematics(frame, &q, &qd, &mut fk).unwrap();
            assert_eq!(Panda.frame_position(frame, &q).unwrap(), fk.position);
            task[0] = task[0].max((fk.position - vector::<3>(&want["position"])).amax());
            task[1] = task[1].max(rel(&fk.jacobian, &matrix::<3, N>(&want["jacobian"])));
            let want_bias: Vector3<f64> = vector::<3>(&want["bias"]);
            task[2] = task[2].max(rel(&fk.bias, &want_bias));
        }
        println!(
            "{name}: M {:.1e}, b and g {:.1e}, tau {:.1e}, energies {:.1e}; tasks: position {:.1e} m, J {:.1e}, Jdot qd {:.1e}",
            errors[0], errors[1], errors[2], errors[3], task[0], task[1], task[2]
        );
        for (w, e) in worst.iter_mut().zip(errors.iter().chain(&task)) {
            *w = w.max(*e);
        }
    }
    println!("worst over the cases: {worst:?}");
    // Independent libraries agree to round-off: 1e-12 relative leaves a thousand ulps.
    for (what, w) in ["M", "b", "tau", "energy", "position", "J", "Jdot qd"]
        .iter()
        .zip(worst)
    {
        assert!(w < 1e-12, "{what}: {w:e} relative to pinocchio");
    }
}

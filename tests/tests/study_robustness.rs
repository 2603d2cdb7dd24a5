//! The robustness study: its nominal point is the plain run bit for bit, the mismatch lives in
//! the plant only (a payload's dynamics against finite differences of its potential energy,
//! a uniform mass scale leaving the torque-free motion unchanged), and the result does not
//! depend on the number of threads.

use hmpc::mpc_run::nominal_stages;
use hmpc::plant::{constrained_acceleration, constrained_acceleration_of, Mismatch};
use hmpc::robots::{simulate_file, Job};
use hmpc::scenario::{set, Scenario};
use hmpc::study;
use hmpc_core::model::RobotModel;
use hmpc_core::models::ScorpioReduced;
use nalgebra::SVector;

fn paper_file() -> hmpc::scenario::file::ScenarioFile {
    let path = format!("{}/../scenarios/paper.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    // A small grid: the nominal point and one mismatch of each kind.
    set::load(
        &text,
        &path,
        &[
            "study.payload=[0.0, 1.0]".into(),
            "study.mass_scale=[1.0, 1.2]".into(),
            "study.noise=[[0.0, 0.0], [1e-3, 1e-2]]".into(),
            "study.torque_limit=[\"none\", 0.6]".into(),
        ],
    )
    .unwrap()
}

#[test]
fn the_nominal_point_is_the_plain_run_and_threads_do_not_change_the_result() {
    let file = paper_file();
    let one = study::run(&file, 7, 1, &|| {}).unwrap();
    let two = study::run(&file, 7, 2, &|| {}).unwrap();
    assert_eq!(one.to_json(), two.to_json());
    assert_eq!(one.points.len(), 16);
    let (p, outs) = &one.points[0];
    assert_eq!(
        (p.payload, p.mass_scale, p.noise, p.torque_scale),
        (0.0, 1.0, [0.0, 0.0], None)
    );
    let mpc = Job::closed_loop_mpc();
    for (out, job) in outs.iter().zip([Job::Wbc, mpc]) {
        let plain = simulate_file(&file, &job, true).unwrap();
        let m = hmpc::metrics::Metrics::of(&plain.run);
        let s = out.result.as_ref().unwrap();
        assert_eq!(
            s.accumulated_error_norm, m.accumulated_error_norm,
            "{job:?}"
        );
        assert_eq!(
            s.hierarchy_held_fraction, m.hierarchy_held_fraction,
            "{job:?}"
        );
    }
    // Every mismatch moves the result.
    let base = outs[1].result.as_ref().unwrap().accumulated_error_norm;
    for (p, outs) in &one.points[1..] {
        if let Ok(s) = &outs[1].result {
            assert_ne!(s.accumulated_error_norm, base, "{p:?}");
        }
    }
}

#[test]
fn a_payload_changes_the_plant_not_the_controllers_model() {
    let file = paper_file();
    let point = study::Point {
        index: 3,
        payload: 2.0,
        mass_scale: 1.0,
        noise: [0.0, 0.0],
        torque_scale: None,
    };
    let loaded: Scenario<ScorpioReduced, 8, 4, 4, 2> =
        study::variant(&file, &point, 1).build().unwrap();
    let plain: Scenario<ScorpioReduced, 8, 4, 4, 2> = file.build().unwrap();
    // The controllers see the same model and nominal; only the plant's settings differ.
    assert_eq!(loaded.model, plain.model);
    assert_eq!(loaded.tasks, plain.tasks);
    let (a, b) = (
        nominal_stages(&loaded, 10).unwrap(),
        nominal_stages(&plain, 10).unwrap(),
    );
    assert!(a
        .iter()
        .zip(&b)
        .all(|(x, y)| x.q == y.q && x.gamma == y.gamma));
    assert_eq!(loaded.plant.mismatch.payload, 2.0);
    assert_eq!(loaded.plant.mismatch.payload_frame, ScorpioReduced::WRIST);
    assert_eq!(plain.plant.mismatch, Mismatch::NONE);
}

#[test]
fn the_payload_is_a_point_mass_and_a_uniform_mass_scale_keeps_the_free_motion() {
    let model = ScorpioReduced;
    let q = SVector::<f64, 8>::from(ScorpioReduced::PAPER_INITIAL);
    let zero = SVector::<f64, 8>::zeros();
    let payload = Mismatch {
        payload: 1.5,
        payload_frame: ScorpioReduced::WRIST,
        ..Mismatch::NONE
    };
    // At rest under τ the plant's acceleration changes, and the extra generalised gravity force
    // is the gradient of the payload's potential energy m g z(q) (central differences).
    let tau = SVector::<f64, 8>::from([0.0, 5.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0]);
    let (a0, _) = constrained_acceleration(&model, &q, &zero, &tau, 0.0).unwrap();
    let (a1, _) = constrained_acceleration_of(&model, &payload, &q, &zero, &tau, 0.0).unwrap();
    assert!((a1 - a0).amax() > 1e-3);
    let z = |q: &SVector<f64, 8>| model.frame_position(ScorpioReduced::WRIST, q).unwrap().z;
    let h = 1e-6;
    let mut grad = SVector::<f64, 8>::zeros();
    for j in 0..8 {
        let (mut p, mut n) = (q, q);
        p[j] += h;
        n[j] -= h;
        grad[j] = 1.5 * 9.81 * (z(&p) - z(&n)) / (2.0 * h);
    }
    // The generalised gravity force the payload adds, J_zᵀ m g, is that gradient.
    let mut jac = hmpc_core::model::FrameKinematics::<f64, 8>::zeros();
    model
        .frame_kinematics(ScorpioReduced::WRIST, &q, &zero, &mut jac)
        .unwrap();
    let j_z = jac.jacobian.row(2).transpose();
    let analytic = j_z * (1.5 * 9.81);
    assert!(
        (analytic - grad).amax() < 1e-6 * (1.0 + grad.amax()),
        "{analytic} vs {grad}"
    );
    // A uniform mass scale: free motion (τ = 0) is the same, a torque's effect shrinks.
    let heavy = Mismatch {
        mass_scale: 1.2,
        ..Mismatch::NONE
    };
    let (f0, _) = constrained_acceleration(&model, &q, &zero, &zero, 0.0).unwrap();
    let (f1, _) = constrained_acceleration_of(&model, &heavy, &q, &zero, &zero, 0.0).unwrap();
    assert!((f1 - f0).amax() < 1e-9 * (1.0 + f0.amax()), "{f1} vs {f0}");
    let (t1, _) = constrained_acceleration_of(&model, &heavy, &q, &zero, &tau, 0.0).unwrap();
    let expected = f0 + (a0 - f0) / 1.2;
    assert!(
        (t1 - expected).amax() < 1e-9 * (1.0 + expected.amax()),
        "{t1} vs {expected}"
    );
}

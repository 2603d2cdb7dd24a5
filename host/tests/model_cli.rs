//! `hmpc model`: the JSON report has exactly the documented keys and agrees with the library;
//! bad arguments give a clear message and a non-zero exit.

use hmpc_core::model::RobotModel;
use hmpc_core::models::{Panda, ScorpioReduced};
use nalgebra::{SMatrix, SVector};
use serde_json::Value;
use std::process::{Command, Output};

fn hmpc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hmpc"))
        .arg("model")
        .args(args)
        .output()
        .expect("run hmpc")
}

fn json(args: &[&str]) -> Value {
    let out = hmpc(args);
    assert!(
        out.status.success(),
        "hmpc model {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

fn keys(v: &Value) -> Vec<String> {
    let mut k: Vec<String> = v.as_object().expect("object").keys().cloned().collect();
    k.sort();
    k
}

fn matrix<const R: usize, const C: usize>(v: &Value) -> SMatrix<f64, R, C> {
    let rows = v.as_array().expect("rows");
    assert_eq!(rows.len(), R);
    SMatrix::from_fn(|r, c| {
        rows[r].as_array().expect("row")[c]
            .as_f64()
            .expect("number")
    })
}

#[test]
fn json_report_at_paper_initial_has_exactly_the_documented_keys() {
    let v = json(&[
        "--robot",
        "scorpio-reduced",
        "--at",
        "paper-initial",
        "--json",
    ]);
    let mut expected = vec![
        "robot",
        "q",
        "qd",
        "joint_names",
        "mass_matrix",
        "bias",
        "constraint_jacobian",
        "constraint_bias",
        "loop_residual",
        "tasks",
    ];
    expected.sort();
    assert_eq!(keys(&v), expected);
    assert_eq!(v["robot"], "scorpio-reduced");
    assert_eq!(v["joint_names"][1], "pitch1");
    let mut tasks = keys(&v["tasks"]);
    tasks.sort();
    assert_eq!(tasks, ["elbow", "wrist"]);
    assert_eq!(keys(&v["tasks"]["elbow"]), ["jacobian", "position"]);
    let elbow = &v["tasks"]["elbow"]["position"];
    assert!((elbow[0].as_f64().unwrap() - 0.0780).abs() < 1e-4);
    assert!((elbow[2].as_f64().unwrap() + 0.3622).abs() < 1e-4);

    // Same numbers as the library.
    let q = SVector::<f64, 8>::from(ScorpioReduced::PAPER_INITIAL);
    let mut mass = SMatrix::<f64, 8, 8>::zeros();
    ScorpioReduced.mass_matrix(&q, &mut mass);
    assert!((matrix::<8, 8>(&v["mass_matrix"]) - mass).amax() < 1e-12);
    let jc = matrix::<4, 8>(&v["constraint_jacobian"]);
    let mut jc_lib = SMatrix::<f64, 4, 8>::zeros();
    ScorpioReduced.constraint_jacobian(&q, &mut jc_lib);
    assert!((jc - jc_lib).amax() < 1e-12);
}

#[test]
fn tau_adds_forward_dynamics_and_its_derivatives() {
    let q = "0.1,0.2,-0.2,0.2,0.3,0.4,-0.4,0.4,0.0,0.1,0.2";
    let v = json(&[
        "--robot",
        "scorpio",
        "--q",
        q,
        "--qd",
        "0,0,0,0,0,0,0,0,0,0,0.5",
        "--tau",
        "1,2,0,0,1,1,0,0,0,0,0",
        "--json",
    ]);
    for k in [
        "forward_dynamics",
        "forward_dynamics_dq",
        "forward_dynamics_dqd",
    ] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    assert_eq!(v["forward_dynamics"].as_array().unwrap().len(), 11);
    let dq = matrix::<11, 11>(&v["forward_dynamics_dq"]);
    assert!(dq.iter().all(|x| x.is_finite()) && dq.amax() > 0.0);
    assert_eq!(v["qd"][10].as_f64(), Some(0.5));
}

#[test]
fn text_output_names_every_block() {
    let out = hmpc(&["--robot", "scorpio", "--at", "paper-initial"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for k in [
        "mass_matrix:",
        "bias:",
        "constraint_jacobian:",
        "constraint_bias:",
        "loop_residual:",
        "tasks.wrist.position:",
        "tasks.elbow.jacobian:",
    ] {
        assert!(text.contains(k), "missing {k} in\n{text}");
    }
}

fn fails_with(args: &[&str], message: &str) {
    let out = hmpc(args);
    assert!(!out.status.success(), "hmpc model {args:?} succeeded");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(message),
        "stderr {err:?} does not contain {message:?}"
    );
}

#[test]
fn bad_arguments_are_clear_errors_with_nonzero_exit() {
    fails_with(
        &["--robot", "scorpio-reduced", "--q", "0,0,0"],
        "--q: expected 8 comma-separated values for scorpio-reduced",
    );
    fails_with(
        &["--robot", "scorpio-reduced", "--q", "0,0,0,nan,0,0,0,0"],
        "--q: value 4 ('nan') is not finite",
    );
    fails_with(
        &["--robot", "scorpio-reduced", "--q", "0,0,0,x,0,0,0,0"],
        "--q: value 4 ('x') is not a number",
    );
    fails_with(
        &["--robot", "scorpio", "--at", "paper-initial", "--qd", "1,2"],
        "--qd: expected 11",
    );
    fails_with(
        &[
            "--robot",
            "scorpio",
            "--at",
            "paper-initial",
            "--tau",
            "0,0,0,0,0,0,0,0,0,0,inf",
        ],
        "--tau: value 11 ('inf') is not finite",
    );
    fails_with(
        &["--robot", "scorpio", "--at", "home"],
        "unknown configuration 'home'",
    );
}

#[test]
fn panda_report_has_the_same_keys_and_the_urdf_names() {
    let q = "0.1,-0.7,0.2,-2.2,0.3,1.6,0.8";
    let v = json(&[
        "--robot",
        "panda",
        "--q",
        q,
        "--qd",
        "0.5,0,0,0,0,0,-0.5",
        "--json",
    ]);
    let scorpio = json(&["--robot", "scorpio", "--at", "paper-initial", "--json"]);
    assert_eq!(keys(&v), keys(&scorpio));
    assert_eq!(v["robot"], "panda");
    let names: Vec<String> = (1..=7).map(|k| format!("panda_joint{k}")).collect();
    assert_eq!(v["joint_names"], serde_json::json!(names));
    assert_eq!(keys(&v["tasks"]), ["ee", "elbow"]);
    // No loops: the constraint blocks are empty.
    assert_eq!(v["constraint_jacobian"], serde_json::json!([]));
    assert_eq!(v["loop_residual"], serde_json::json!([]));
    let qv = SVector::<f64, 7>::from([0.1, -0.7, 0.2, -2.2, 0.3, 1.6, 0.8]);
    let mut mass = SMatrix::<f64, 7, 7>::zeros();
    Panda.mass_matrix(&qv, &mut mass);
    assert_eq!(matrix::<7, 7>(&v["mass_matrix"]), mass);
    let ready = json(&["--robot", "panda", "--at", "ready", "--json"]);
    let ee = &ready["tasks"]["ee"]["position"];
    assert!((ee[0].as_f64().unwrap() - 0.306891).abs() < 1e-6, "{ee}");
    assert!((ee[2].as_f64().unwrap() - 0.486882).abs() < 1e-6, "{ee}");
    fails_with(&["--robot", "panda", "--q", "0,0,0"], "--q: expected 7");
    fails_with(
        &["--robot", "panda", "--at", "paper-initial"],
        "(known: ready)",
    );
}

//! `hmpc simulate` and `hmpc model` refuse a bad choice by naming the argument and the values
//! it takes, with exit code 2 (clap's usage error), before any work.

use std::process::Command;

fn refused(args: &[&str], parts: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_hmpc"))
        .args(args)
        .output()
        .expect("run hmpc");
    assert_eq!(out.status.code(), Some(2), "hmpc {args:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    for p in parts {
        assert!(err.contains(p), "stderr {err:?} does not mention {p:?}");
    }
}

#[test]
fn unknown_choices_are_named_with_the_known_ones() {
    refused(
        &["simulate", "--controller", "pid"],
        &["'pid'", "--controller", "wbc", "mpc"],
    );
    refused(
        &["simulate", "--controller", "mpc", "--mode", "sideways"],
        &["'sideways'", "--mode", "closed-loop", "paper-open-loop"],
    );
    refused(
        &["model", "--robot", "scara", "--at", "ready"],
        &["'scara'", "--robot", "scorpio", "scorpio-reduced", "panda"],
    );
}

fn scenario(name: &str) -> String {
    format!("{}/../scenarios/{name}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn bad_scenarios_keys_and_values_exit_2_naming_them() {
    let paper = scenario("paper.toml");
    refused(
        &["simulate", "--scenario", &paper, "--set", "mpc.horizn=5"],
        &["--set mpc.horizn=5", "unknown field `horizn`"],
    );
    refused(
        &["simulate", "--scenario", &paper, "--set", "tasks.0.kp=-1"],
        &["tasks.0", "BadGain"],
    );
    refused(
        &[
            "simulate",
            "--scenario",
            &paper,
            "--controller",
            "mpc",
            "--set",
            "mpc.horizon=7",
        ],
        &["mpc.horizon = 7", "horizon 10"],
    );
    refused(
        &["simulate", "--scenario", "no/such/file.toml"],
        &["--scenario no/such/file.toml"],
    );
    refused(
        &["simulate", "--scenario", "paper", "--set", "mpc.horizon=5"],
        &["--set", "scenarios/paper.toml"],
    );
}

#[test]
fn a_scenario_file_runs_with_overrides() {
    let out = Command::new(env!("CARGO_BIN_EXE_hmpc"))
        .args([
            "simulate",
            "--scenario",
            &scenario("paper.toml"),
            "--json",
            "--quiet",
        ])
        .args(["--set", "duration=0.1", "--set", "tasks.0.kp=60"])
        .output()
        .expect("run hmpc");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["steps"], 10);
    assert_eq!(v["controller"], "wbc");
}

#[test]
fn the_robustness_study_is_the_same_on_one_and_two_threads_and_refuses_a_bad_grid() {
    let study = |threads: &str| {
        let out = Command::new(env!("CARGO_BIN_EXE_hmpc"))
            .args([
                "study",
                "robustness",
                "--scenario",
                &scenario("paper.toml"),
                "--json",
                "--quiet",
            ])
            .args(["--threads", threads, "--set", "study.payload=[0.0, 1.0]"])
            .args([
                "--set",
                "study.mass_scale=[1.0]",
                "--set",
                "study.torque_limit=[\"none\"]",
            ])
            .output()
            .expect("run hmpc");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let (one, two) = (study("1"), study("2"));
    assert_eq!(one, two);
    let points = one["points"].as_array().unwrap();
    assert_eq!(points.len(), 6);
    for key in [
        "accumulated_error_norm",
        "hierarchy_held_fraction",
        "fallback_steps",
        "rejected_samples",
        "max_abs_torque",
    ] {
        assert!(points[0]["mpc"].get(key).is_some(), "{key}");
    }
    refused(
        &[
            "study",
            "robustness",
            "--scenario",
            &scenario("paper.toml"),
            "--set",
            "study.torque_limit=[-1.0]",
        ],
        &["study.torque_limit.0"],
    );
}

//! Scenario files: `scenarios/paper.toml` is the built-in paper scenario, every shipped file
//! runs both controllers with the paper's report keys, the Panda scenario meets its
//! acceptance figures, and bad keys, values and overrides are refused by name.

use hmpc::metrics::Metrics;
use hmpc::mpc_run::Mode;
use hmpc::robots::{simulate_file, simulate_paper, Job, Outcome, SimulateError};
use hmpc::scenario::file::ScenarioFile;
use hmpc::scenario::{set, PaperScenario, Scenario};
use hmpc_core::models::{Panda, ScorpioReduced};
use serde_json::Value;

fn path(name: &str) -> String {
    format!("{}/../scenarios/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn load(name: &str, overrides: &[&str]) -> Result<ScenarioFile, String> {
    let p = path(name);
    let text = std::fs::read_to_string(&p).map_err(|e| format!("{p}: {e}"))?;
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    set::load(&text, &p, &overrides)
}

fn mpc() -> Job {
    Job::closed_loop_mpc()
}

/// The run's report without wall-clock timings.
fn report(outcome: &Outcome) -> Value {
    let mut v = match &outcome.mpc {
        Some(stats) => hmpc::cli::simulate_mpc::summary_json(&outcome.run, stats, Mode::ClosedLoop),
        None => Metrics::of(&outcome.run).to_json(),
    };
    if let Some(o) = v.as_object_mut() {
        o.retain(|k, _| !k.contains("time"));
    }
    v
}

#[test]
fn the_paper_file_is_the_built_in_paper_scenario() {
    let file = load("paper.toml", &[]).unwrap();
    let built: Scenario<ScorpioReduced, 8, 4, 4, 2> = file.build().unwrap();
    assert_eq!(built, PaperScenario::paper());
    for job in [Job::Wbc, mpc()] {
        let from_file = simulate_file(&file, &job, true).unwrap();
        let built_in = simulate_paper(&job, true).unwrap();
        assert_eq!(report(&from_file), report(&built_in), "{job:?}");
        assert_eq!(from_file.run.samples, built_in.run.samples, "{job:?}");
    }
}

#[test]
fn every_shipped_file_runs_both_controllers_with_the_paper_keys() {
    let paper_wbc = report(&simulate_paper(&Job::Wbc, true).unwrap());
    let paper_mpc = report(&simulate_paper(&mpc(), true).unwrap());
    let keys = |v: &Value| -> Vec<String> { v.as_object().unwrap().keys().cloned().collect() };
    for name in [
        "paper.toml",
        "panda.toml",
        "paper-faults.toml",
        "paper-binding.toml",
    ] {
        let file = load(name, &[]).unwrap();
        let steps = file.steps().unwrap();
        for (job, reference) in [(Job::Wbc, &paper_wbc), (mpc(), &paper_mpc)] {
            let outcome = simulate_file(&file, &job, true).unwrap();
            assert_eq!(keys(&report(&outcome)), keys(reference), "{name} {job:?}");
            assert_eq!(outcome.run.samples.len(), steps + 1, "{name}");
            let csv = outcome.run.to_csv();
            let header = csv.lines().next().unwrap();
            assert!(header.starts_with("t,q0,"), "{name}: {header}");
            for task in &file.tasks {
                for axis in &task.axes {
                    let column =
                        format!("{}_{}_error", task.name, format!("{axis:?}").to_lowercase());
                    assert!(header.contains(&column), "{name}: no {column} in {header}");
                }
            }
            assert!(header.ends_with(",loop_residual"), "{name}");
        }
    }
}

#[test]
fn the_panda_mpc_beats_the_wbc_keeps_the_hierarchy_and_its_torque_limits() {
    let file = load("panda.toml", &[]).unwrap();
    let wbc = simulate_file(&file, &Job::Wbc, true).unwrap();
    let mpc = simulate_file(&file, &mpc(), true).unwrap();
    let (w, m) = (Metrics::of(&wbc.run), Metrics::of(&mpc.run));
    println!("{}\n{}", w.summary(), m.summary());
    let ratio = m.accumulated_error_norm / w.accumulated_error_norm;
    assert!(ratio <= 0.9, "MPC / WBC accumulated error {ratio}");
    assert!(
        m.hierarchy_held_fraction >= 0.95,
        "{}",
        m.hierarchy_held_fraction
    );
    let stats = mpc.mpc.unwrap();
    assert_eq!(stats.fallback_steps, 0);
    let solves = stats.solver.times_us.len();
    assert_eq!(stats.solver.status_counts.get("solved"), Some(&solves));
    assert_eq!(
        solves,
        file.steps().unwrap().div_ceil(file.mpc.replan_period)
    );
    // Every commanded torque within the URDF's effort limits.
    for s in &mpc.run.samples {
        for (g, limit) in s.gamma.iter().zip(Panda::EFFORT_LIMITS) {
            assert!(
                g.abs() <= limit * (1.0 + 1e-9),
                "t = {}: |{g}| > {limit}",
                s.t
            );
        }
    }
}

fn refused(text: &str, overrides: &[&str], parts: &[&str]) {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let err = match set::load(text, "test.toml", &overrides) {
        Err(e) => e,
        Ok(file) => match simulate_file(&file, &Job::Wbc, true) {
            Err(SimulateError::Scenario(e)) => e,
            other => panic!("accepted: {:?}", other.map(|o| o.run.steps)),
        },
    };
    for p in parts {
        assert!(err.contains(p), "error {err:?} does not mention {p:?}");
    }
}

fn paper_text() -> String {
    std::fs::read_to_string(path("paper.toml")).unwrap()
}

#[test]
fn unknown_keys_are_refused_with_their_name_and_line() {
    let text = paper_text();
    let line = text
        .lines()
        .position(|l| l.starts_with("replan_period"))
        .unwrap()
        + 1;
    let bad = text.replace("replan_period = 3", "replan_periods = 3");
    refused(&bad, &[], &["replan_periods", &format!("line {line}")]);
    refused(
        &format!("colour = \"red\"\n{text}"),
        &[],
        &["colour", "line 1"],
    );
    let in_task = text.replacen("weight = 1.0", "wieght = 1.0", 1);
    refused(&in_task, &[], &["wieght"]);
}

#[test]
fn bad_values_are_refused_naming_the_key() {
    let text = paper_text();
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "frame = \"wrist\"",
            "frame = \"hand\"",
            &["tasks.0.frame", "hand", "elbow, wrist"],
        ),
        (
            "configuration = \"paper-initial\"",
            "configuration = \"home\"",
            &["initial.configuration", "home", "paper-initial"],
        ),
        (
            "duration = 0.8 ",
            "duration = 0.805 ",
            &["duration", "whole number"],
        ),
        (
            "replan_period = 3",
            "replan_period = 11",
            &["mpc.replan_period", "1..=10"],
        ),
        (
            "kp = 40.0    # 1/s²",
            "kp = -40.0    # 1/s²",
            &["tasks.0", "BadGain"],
        ),
        (
            "kv = 2.0     # 1/s",
            "kv = [2.0, 2.0, 2.0]     # 1/s",
            &["tasks.0.kv", "3 values for 2 axes"],
        ),
        (
            "{ t = 0.8, position = [-0.0469, -0.5634] }",
            "{ t = 0.0, position = [-0.0469, -0.5634] }",
            &["tasks.0.waypoints.1", "TimeNotIncreasing"],
        ),
        (
            "{ t = 0.8, position = [-0.0469, -0.5634] }",
            "{ t = 0.8, position = [-0.0469] }",
            &["tasks.0.waypoints.1.position", "1 values for 2 axes"],
        ),
        (
            "robot = \"scorpio-reduced\"",
            "robot = \"scara\"",
            &["robot", "scara", "scorpio-reduced, panda"],
        ),
        (
            "axes = [\"x\", \"y\"]",
            "axes = [\"x\", \"w\"]",
            &["unknown variant", "w"],
        ),
        ("step = 0.001 ", "step = 0.0 ", &["plant.step"]),
    ];
    for (from, to, parts) in cases {
        assert!(text.contains(from), "{from}");
        refused(&text.replacen(from, to, 1), &[], parts);
    }
    // A layout the build does not have is named with the ones it has.
    let file = set::load(&text, "t", &["mpc.horizon=7".into()]).unwrap();
    match simulate_file(&file, &mpc(), true) {
        Err(SimulateError::Scenario(e)) => {
            assert!(
                e.contains("mpc.horizon = 7") && e.contains("horizon 5"),
                "{e}"
            )
        }
        other => panic!("accepted: {:?}", other.is_ok()),
    }
}

#[test]
fn overrides_change_the_named_key_and_bad_ones_are_refused() {
    let text = paper_text();
    let file = set::load(
        &text,
        "t",
        &["mpc.horizon=5".into(), "tasks.0.kp=60".into()],
    )
    .unwrap();
    assert_eq!(file.mpc.horizon, 5);
    let scenario: Scenario<ScorpioReduced, 8, 4, 4, 2> = file.build().unwrap();
    assert_eq!(scenario.horizon, 5);
    let wrist = &scenario.tasks.tasks()[0];
    assert_eq!(wrist.kp.as_slice()[..2], [60.0, 60.0]);
    assert_eq!(scenario.tasks.tasks()[1].kp.as_slice()[..2], [40.0, 40.0]);
    // The N_p = 5 layout runs.
    let outcome = simulate_file(&file, &mpc(), true).unwrap();
    assert_eq!(outcome.mpc.unwrap().fallback_steps, 0);
    // Strings, arrays and new keys of a table the format has.
    let file = set::load(
        &text,
        "t",
        &[
            "mpc.hierarchy=off".into(),
            "tasks.1.waypoints.1.position=[0.2, -0.2]".into(),
            "limits.torque=30".into(),
        ],
    )
    .unwrap();
    assert_eq!(format!("{:?}", file.mpc.hierarchy), "Off");
    assert_eq!(file.tasks[1].waypoints[1].position, [0.2, -0.2]);
    let scenario: Scenario<ScorpioReduced, 8, 4, 4, 2> = file.build().unwrap();
    assert_eq!(scenario.mpc.torque_limit.map(|l| l.max()), Some(30.0));
    for (arg, parts) in [
        ("mpc.horizn=5", &["--set mpc.horizn=5", "horizn"][..]),
        (
            "mpc.horizon=five",
            &["--set mpc.horizon=five", "invalid type"][..],
        ),
        (
            "tasks.5.kp=1",
            &["--set tasks.5.kp=1", "index 5 past the 2 entries"][..],
        ),
        ("tasks.x.kp=1", &["'x' is not an index"][..]),
        ("mpc.horizon", &["expected KEY=VALUE"][..]),
        ("name.first=1", &["'name' is not a table or an array"][..]),
    ] {
        refused(&text, &[arg], parts);
    }
}

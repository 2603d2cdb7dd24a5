//! `hmpc qcqp solve`: file format, JSON output, solver/precision switches and bad input.

use std::path::PathBuf;
use std::process::Command;

fn write(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hmpc-qcqp-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_hmpc"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

const BALL: &str = r#"{"q": [1, -2, 2], "quadratic": [{"P": [[1,0,0],[0,1,0],[0,0,1]], "q": [0,0,0], "r": -0.5}]}"#;

#[test]
fn solves_a_file_with_both_solvers_and_precisions() {
    let path = write("ball.json", BALL);
    let file = path.to_str().unwrap();
    for extra in [
        &["--solver", "hmpc"][..],
        &["--solver", "clarabel"],
        &["--precision", "f32"],
    ] {
        let mut args = vec!["qcqp", "solve", file, "--json"];
        args.extend_from_slice(extra);
        let (code, stdout, stderr) = run(&args);
        assert_eq!(code, 0, "{extra:?}: {stderr}");
        let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
        assert!(
            v["status"] == "solved" || v["status"] == "almost_solved",
            "{v}"
        );
        // Minimiser of qᵀx on the unit ball: −q/‖q‖, objective −3.
        assert!((v["objective"].as_f64().unwrap() + 3.0).abs() < 1e-3, "{v}");
        let x: Vec<f64> = v["x"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert!((x[1] - 2.0 / 3.0).abs() < 1e-3);
        assert!(v["iterations"].as_u64().unwrap() > 0);
        assert!(v["solver"] == "hmpc" || v["solver"] == "clarabel");
    }
}

#[test]
fn infeasible_problem_reports_its_status() {
    let path = write(
        "infeasible.json",
        r#"{"q": [0, 0], "A": [[1, 1]], "b": [3], "lower": [0, 0], "upper": [1, 1]}"#,
    );
    let (code, stdout, _) = run(&["qcqp", "solve", path.to_str().unwrap(), "--json"]);
    assert_eq!(code, 1);
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["status"], "primal_infeasible");
}

#[test]
fn bad_files_name_the_field() {
    let cases = [
        ("{not json", "malformed JSON"),
        (
            r#"{"q": [1, 2], "P": [[1, 2], [0, 1]]}"#,
            "`P` is not symmetric",
        ),
        (
            r#"{"q": [1, 2], "P": [[1, 0], [0, -1]]}"#,
            "`P` is not positive semidefinite",
        ),
        (
            r#"{"q": [1, 2], "A": [[1, 0, 3]], "b": [1]}"#,
            "`A[0]` has 3 entries, expected 2",
        ),
        (
            r#"{"q": [1, 2], "A": [[1, 0]], "b": [1, 2]}"#,
            "`b` has 2 entries, expected 1",
        ),
        (r#"{"q": [1, "x"]}"#, "`q[1]`"),
        (
            r#"{"q": [1, 2], "quadratic": [{"P": [[1, 0], [0, -2]], "q": [0, 0], "r": 0}]}"#,
            "`quadratic[0].P` is not positive semidefinite",
        ),
        (
            r#"{"q": [1, 2], "quadratic": [{"P": [[1, 1], [0, 1]]}]}"#,
            "`quadratic[0].P` is not symmetric",
        ),
        (
            r#"{"q": [1, 2], "G": [[1, 0]]}"#,
            "`G` is given but `h` is missing",
        ),
        (r#"{"q": [1, 2], "typo": 1}"#, "unknown field `typo`"),
        (
            r#"{"q": [1, 2], "lower": [0, 3], "upper": [1, 2]}"#,
            "`lower[1]` is above `upper[1]`",
        ),
        (r#"{"q": [1e999, 2]}"#, "q"),
    ];
    for (i, (text, expected)) in cases.iter().enumerate() {
        let path = write(&format!("bad{i}.json"), text);
        let (code, _, stderr) = run(&["qcqp", "solve", path.to_str().unwrap()]);
        assert_eq!(code, 2, "{text}: {stderr}");
        assert!(stderr.contains(expected), "{text}: got {stderr}");
    }
    let (code, _, stderr) = run(&["qcqp", "solve", "/nonexistent/file.json"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("cannot read"));
}

#[test]
fn the_method_is_chosen_and_reported_with_the_solve_time() {
    let path = write(
        "method.json",
        r#"{"P": [[2, 0], [0, 2]], "q": [-2, -5], "A": [[1, 1]], "b": [1], "lower": [null, -1], "upper": [2, null]}"#,
    );
    let file = path.to_str().unwrap();
    for (method, reported) in [
        ("interior-point", "interior-point"),
        ("auto", "active-set"),
        ("active-set", "active-set"),
    ] {
        let (code, out, err) = run(&[
            "qcqp", "solve", file, "--json", "--method", method, "--repeat", "3",
        ]);
        assert_eq!(code, 0, "{method}: {err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(v["method"], reported, "{method}");
        assert_eq!(v["status"], "solved", "{method}");
        assert!(
            v["time_us"].as_f64().is_some_and(|t| t > 0.0),
            "{method}: {out}"
        );
        assert!(
            (v["objective"].as_f64().unwrap() + 4.125).abs() < 1e-8,
            "{method}"
        );
    }
    let (code, _, err) = run(&["qcqp", "solve", file, "--method", "simplex"]);
    assert_eq!(code, 2);
    assert!(err.contains("--method"), "{err}");
}

/// `--polish off` returns the interior point's own point (µ-close, as QOCO's and Clarabel's),
/// `on` (the default) its active-set polish (the minimiser to rounding); anything else is
/// refused by name.
#[test]
fn the_polish_can_be_switched_off() {
    let path = write(
        "polish.json",
        r#"{"P": [[2, 0], [0, 2]], "q": [-2, -5], "A": [[1, 1]], "b": [1], "lower": [null, -1], "upper": [2, null]}"#,
    );
    let file = path.to_str().unwrap();
    let solve = |polish: &str| {
        let (code, out, err) = run(&["qcqp", "solve", file, "--json", "--polish", polish]);
        assert_eq!(code, 0, "{polish}: {err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(v["status"], "solved", "{polish}");
        assert_eq!(v["method"], "interior-point", "{polish}");
        let x: Vec<f64> = v["x"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        (x, v["objective"].as_f64().unwrap())
    };
    let (polished, f_polished) = solve("on");
    let (raw, f_raw) = solve("off");
    // The minimiser is (−1/4, 5/4) (inside the bounds), objective −4.125.
    let error = |x: &[f64]| (x[0] + 0.25).abs().max((x[1] - 1.25).abs());
    assert!(error(&polished) < 1e-10, "{polished:?}");
    assert!(error(&raw) < 1e-6, "{raw:?}");
    assert!(error(&polished) < error(&raw), "{polished:?} vs {raw:?}");
    assert!((f_polished + 4.125).abs() < 1e-9, "{f_polished}");
    assert!((f_raw + 4.125).abs() < 1e-6, "{f_raw}");
    assert!(
        raw != polished,
        "the unpolished point is the interior point's, µ-close"
    );
    let (code, _, err) = run(&["qcqp", "solve", file, "--polish", "maybe"]);
    assert_eq!(code, 2);
    assert!(err.contains("--polish"), "{err}");
}

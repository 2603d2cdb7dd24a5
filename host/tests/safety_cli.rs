//! The command line under hostile input (the issue "Safe under bad samples and hostile input"):
//! oversized and duplicate-key QCQP files are refused before any large allocation, `model`
//! reports an overflowed result instead of printing `null`, and `--out` is checked before the
//! run. Each aborted, hung, printed `null` or ran the whole job before.

use std::process::{Command, Output};

fn hmpc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hmpc"))
        .args(args)
        .output()
        .expect("run hmpc")
}

fn temp(name: &str, text: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("hmpc-safety-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn refused(out: &Output, code: i32, parts: &[&str]) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "stderr: {err}");
    for p in parts {
        assert!(err.contains(p), "stderr {err:?} does not mention {p:?}");
    }
}

#[test]
fn oversized_and_duplicate_key_qcqp_files_are_refused_before_allocating() {
    // 100,000 variables: P would be 80 GB (it aborted with "memory allocation ... failed").
    let ones = vec!["1"; 100_000].join(",");
    let big = temp("big.json", &format!("{{\"q\": [{ones}]}}"));
    refused(
        &hmpc(&["qcqp", "solve", big.to_str().unwrap()]),
        2,
        &["100000", "at most 1000 variables"],
    );
    // 5,000 rows of G on 2 variables (it took 235 s).
    let rows = vec!["[1, 0]"; 5000].join(",");
    let h = vec!["1"; 5000].join(",");
    let tall = temp(
        "tall.json",
        &format!("{{\"q\": [1, 1], \"G\": [{rows}], \"h\": [{h}]}}"),
    );
    refused(
        &hmpc(&["qcqp", "solve", tall.to_str().unwrap()]),
        2,
        &["5000 rows", "at most 1000"],
    );
    // A key twice (it took the last silently).
    let dup = temp("dup.json", "{\"q\": [1, 2], \"q\": [3, 4]}");
    refused(
        &hmpc(&["qcqp", "solve", dup.to_str().unwrap()]),
        2,
        &["duplicate key `q`"],
    );
    // A file past the byte limit is not even read.
    let huge = temp("huge.json", &" ".repeat((16 << 20) + 1));
    refused(
        &hmpc(&["qcqp", "solve", huge.to_str().unwrap()]),
        2,
        &["bytes, at most"],
    );
    // The iteration budget is an argument, named when out of range.
    let ok = temp("ok.json", "{\"P\": [[2, 0], [0, 2]], \"q\": [-2, -5]}");
    let out = hmpc(&[
        "qcqp",
        "solve",
        ok.to_str().unwrap(),
        "--max-iterations",
        "0",
    ]);
    refused(&out, 2, &["--max-iterations"]);
}

#[test]
fn model_reports_an_overflowed_result_instead_of_null() {
    let out = hmpc(&[
        "model",
        "--robot",
        "scorpio-reduced",
        "--q",
        "0,0,0,0,0,0,0,0",
        "--qd",
        "1e160,1e160,1e160,1e160,1e160,1e160,1e160,1e160",
        "--json",
    ]);
    refused(&out, 1, &["bias[0]", "overflow"]);
    assert!(out.stdout.is_empty());
}

#[test]
fn an_unwritable_out_directory_is_refused_before_the_run() {
    let file = temp("not-a-directory", "");
    let out_dir = file.join("out");
    let out = hmpc(&["simulate", "--quiet", "--out", out_dir.to_str().unwrap()]);
    refused(&out, 2, &["--out"]);
    assert!(
        out.stdout.is_empty(),
        "the run happened: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    let out = hmpc(&[
        "paper",
        "--quiet",
        "--check-against",
        "none",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    refused(&out, 1, &["--out"]);
    assert!(out.stdout.is_empty());
}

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

//! The command line never panics on its standard output: a full disk is an error naming stdout
//! with a non-zero exit; a reader that closed the pipe early ends the command quietly with
//! status 141 (as `SIGPIPE` would). One test: run in parallel with the other, a concurrently
//! spawned child can hold the pipe's read end open for a moment and hide the closed pipe.

use std::fs::OpenOptions;
use std::process::{Command, Stdio};

fn hmpc(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hmpc"));
    c.args(args);
    c
}

const COMMANDS: [&[&str]; 3] = [
    &["model", "--robot", "scorpio", "--at", "paper-initial"],
    &["model", "--robot", "panda", "--at", "ready", "--json"],
    &["simulate", "--controller", "wbc", "--quiet", "--json"],
];

#[test]
fn stdout_errors_never_panic() {
    a_full_disk_is_an_error_not_a_panic();
    a_closed_pipe_ends_the_command_quietly();
}

fn a_full_disk_is_an_error_not_a_panic() {
    for args in COMMANDS {
        let full = OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .expect("/dev/full");
        let out = hmpc(args)
            .stdout(Stdio::from(full))
            .output()
            .expect("run hmpc");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "hmpc {args:?}: {err}");
        assert!(
            err.contains("cannot write to stdout"),
            "hmpc {args:?}: {err}"
        );
        assert!(!err.contains("panicked"), "hmpc {args:?}: {err}");
    }
}

fn a_closed_pipe_ends_the_command_quietly() {
    for args in COMMANDS {
        // The reading end closed before the command starts, as `| head -0` would (closing it
        // after the spawn raced the command: a short output could be written whole first).
        let (reader, writer) = std::io::pipe().expect("pipe");
        drop(reader);
        let out = hmpc(args)
            .stdout(Stdio::from(writer))
            .stderr(Stdio::piped())
            .output()
            .expect("run hmpc");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            out.status.code(),
            Some(141),
            "hmpc {args:?}: {:?} {err}",
            out.status
        );
        assert!(err.is_empty(), "hmpc {args:?}: {err}");
        assert!(!err.contains("panicked"), "hmpc {args:?}: {err}");
    }
}

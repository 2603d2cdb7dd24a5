//! `hmpc pil` refuses a bad argument by naming it, with exit code 2, before it starts QEMU
//! (the PIL run itself needs the firmware and QEMU: `scripts/pil-report.sh`, which CI runs).

use std::process::Command;

fn refused(args: &[&str], parts: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_hmpc"))
        .arg("pil")
        .args(args)
        .output()
        .expect("run hmpc");
    assert_eq!(out.status.code(), Some(2), "hmpc pil {args:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    for p in parts {
        assert!(err.contains(p), "stderr {err:?} does not mention {p:?}");
    }
}

#[test]
fn bad_arguments_exit_2_naming_them() {
    // Any existing file passes the firmware check; the argument checks come before QEMU.
    let elf = env!("CARGO_BIN_EXE_hmpc");
    refused(
        &["--firmware", "/no/such/firmware.elf"],
        &["--firmware", "no such file"],
    );
    refused(
        &["--firmware", elf, "--icount-shift", "2"],
        &["--icount-shift 2", "125 M instructions/s"],
    );
    refused(
        &["--firmware", elf, "--link-fault", "crc10"],
        &["--link-fault crc10", "KIND@PERIOD"],
    );
    refused(
        &["--firmware", elf, "--link-fault", "bitrot@3"],
        &["'bitrot'", "crc", "drop", "sequence", "garbage", "reply"],
    );
    refused(
        &["--firmware", elf, "--link-fault", "crc@80"],
        &["period 80", "80 periods"],
    );
    let panda = format!("{}/../scenarios/panda.toml", env!("CARGO_MANIFEST_DIR"));
    refused(
        &["--firmware", elf, "--scenario", &panda],
        &["robot = \"panda\"", "scorpio-reduced"],
    );
}

#[test]
fn a_scenario_that_changes_the_compiled_controller_is_refused() {
    let paper = format!("{}/../scenarios/paper.toml", env!("CARGO_MANIFEST_DIR"));
    let elf = env!("CARGO_BIN_EXE_hmpc");
    refused(
        &[
            "--firmware",
            elf,
            "--scenario",
            &paper,
            "--set",
            "mpc.terminal_weight=3",
        ],
        &["differ", "the firmware's controller"],
    );
}

#[test]
fn link_faults_the_run_cannot_count_and_unmodelled_speeds_are_refused() {
    let elf = env!("CARGO_BIN_EXE_hmpc");
    refused(
        &["--firmware", elf, "--link-fault", "crc@0"],
        &["period 0", "first state"],
    );
    refused(
        &[
            "--firmware",
            elf,
            "--link-fault",
            "crc@5",
            "--link-fault",
            "drop@5",
        ],
        &["two faults at period 5"],
    );
    refused(
        &["--firmware", elf, "--icount-shift", "8"],
        &["--icount-shift 8", "idle"],
    );
    let paper = format!("{}/../scenarios/paper.toml", env!("CARGO_MANIFEST_DIR"));
    refused(
        &[
            "--firmware",
            elf,
            "--scenario",
            &paper,
            "--set",
            "duration=1.0",
        ],
        &["100 control periods", "nominal table", "80"],
    );
}

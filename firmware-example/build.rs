//! Puts `memory.x` and `device.x` (the MPS2-AN386 interrupt names) on the linker search path,
//! adds defmt's linker script when defmt is used, and writes the paper scenario's nominal
//! table (`nominal.rs` in `OUT_DIR`) and the controller settings of the scenario file the
//! firmware is built for (`scenario.rs`: `HMPC_SCENARIO`, default `scenarios/paper.toml`).
//!
//! The scenario file is read by the host's own loader (`hmpc::scenario`), the one definition
//! of what its keys mean. The firmware's types and nominal table are the paper's, so a file may
//! change only what they leave free: the task weights and the hierarchy's mode, penalty and
//! margin (as `scenarios/paper-binding.toml` does); anything else is a build error naming it.
//!
//! The nominal (IK states, WBC torques and forces: `N + N_p + 1` stages) is
//! computed here, in f64, by the same `hmpc-core` code the host runs, and shipped as data: it
//! is not part of the control loop (the paper computes it offline), and built on board in f32
//! it takes another path through the elbow's singularity near the end of the run (see
//! README.md, "f32 and the host").
use hmpc::scenario::{set, PaperScenario};
use hmpc_core::models::ScorpioReduced;
use hmpc_core::mpc::condense::HierarchyMode;
use hmpc_core::mpc::scorpio;
use hmpc_core::nominal::{NominalGenerator, NominalSettings, NominalStage};
use hmpc_core::task::TaskSet;
use nalgebra::SVector;
use std::fmt::Write as _;
use std::{env, fs, path::PathBuf};

/// Numbers per stage in the table: q (8), q̇ (8), Γ (4), F_c (4): what the MPC reads of a stage
/// (its task references come from the trajectory).
const WIDTH: usize = 8 + 8 + 4 + 4;

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    fs::copy("memory.x", out.join("memory.x")).expect("memory.x is next to Cargo.toml");
    fs::copy("device.x", out.join("device.x")).expect("device.x is next to Cargo.toml");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-changed=device.x");
    println!("cargo:rerun-if-changed=build.rs");
    if env::var_os("CARGO_FEATURE_RTT").is_some() && env::var_os("CARGO_FEATURE_QEMU").is_none() {
        println!("cargo:rustc-link-arg=-Tdefmt.x");
    }
    fs::write(out.join("nominal.rs"), nominal_table()).expect("OUT_DIR is writable");
    println!("cargo:rerun-if-env-changed=HMPC_SCENARIO");
    let file = env::var("HMPC_SCENARIO").unwrap_or_else(|_| "../scenarios/paper.toml".into());
    println!("cargo:rerun-if-changed={file}");
    match scenario_settings(&file) {
        Ok(src) => fs::write(out.join("scenario.rs"), src).expect("OUT_DIR is writable"),
        Err(e) => {
            eprintln!("HMPC_SCENARIO={file}: {e}");
            std::process::exit(1);
        }
    }
}

/// What the scenario file `path` sets that the paper's firmware leaves free, as Rust source.
fn scenario_settings(path: &str) -> Result<String, String> {
    let file = set::load_file(std::path::Path::new(path), &[])?;
    if file.robot != "scorpio-reduced" {
        return Err(format!(
            "robot = \"{}\": the firmware is built for scorpio-reduced",
            file.robot
        ));
    }
    let scenario = file.build::<ScorpioReduced, 8, 4, 4, 2>()?;
    let paper = PaperScenario::paper();
    // The scenario with the free settings put back to the paper's must be the paper's.
    let mut fixed = scenario.clone();
    fixed.tasks = TaskSet::new();
    for (task, paper_task) in scenario.tasks.tasks().iter().zip(paper.tasks.tasks()) {
        let task = task
            .with_weight(paper_task.weight)
            .map_err(|e| format!("{e:?}"))?;
        fixed.tasks.push(task).map_err(|e| format!("{e:?}"))?;
    }
    fixed.mpc.condense.hierarchy = paper.mpc.condense.hierarchy;
    fixed.mpc.condense.hierarchy_margin = paper.mpc.condense.hierarchy_margin;
    let differs = |what: &str, same: bool| {
        if same {
            Ok(())
        } else {
            Err(format!(
                "its {what} differ from the paper's, which the firmware's types and nominal \
                 table are built for (a firmware scenario may change the task weights and \
                 mpc.hierarchy, hierarchy_penalty, hierarchy_margin)"
            ))
        }
    };
    differs("tasks", fixed.tasks == paper.tasks)?;
    differs("waypoints", fixed.trajectory == paper.trajectory)?;
    differs(
        "initial state",
        fixed.q0 == paper.q0 && fixed.qd0 == paper.qd0,
    )?;
    differs(
        "control period or duration",
        fixed.dt == paper.dt && fixed.steps == paper.steps,
    )?;
    differs("horizon", fixed.horizon == paper.horizon)?;
    differs(
        "WBC or nominal settings",
        fixed.wbc == paper.wbc && fixed.nominal == paper.nominal,
    )?;
    differs(
        "[mpc], [limits] or [safety] settings",
        fixed.mpc == paper.mpc,
    )?;
    let weights: Vec<String> = scenario
        .tasks
        .tasks()
        .iter()
        .map(|t| format!("{:?}", t.weight))
        .collect();
    let hierarchy = match scenario.mpc.condense.hierarchy {
        HierarchyMode::Off => "HierarchyMode::Off".to_string(),
        HierarchyMode::Hard => "HierarchyMode::Hard".to_string(),
        HierarchyMode::Elastic { penalty } => {
            format!("HierarchyMode::Elastic {{ penalty: lit({penalty:?}) }}")
        }
    };
    let paper_controller = scenario.tasks == paper.tasks && scenario.mpc == paper.mpc;
    let mut src = String::new();
    let _ = writeln!(src, "// Generated by build.rs from {path}.");
    let _ = writeln!(src, "/// The scenario's name.");
    let _ = writeln!(src, "pub const NAME: &str = {:?};", scenario.name);
    let _ = writeln!(
        src,
        "/// The scenario's controller is the paper's (`scorpio::paper_settings`, `paper_tasks`)."
    );
    let _ = writeln!(
        src,
        "pub const PAPER_CONTROLLER: bool = {paper_controller};"
    );
    let _ = writeln!(src, "/// Task weights, highest priority first.");
    let _ = writeln!(
        src,
        "pub const TASK_WEIGHTS: [f64; {}] = [{}];",
        weights.len(),
        weights.join(", ")
    );
    let _ = writeln!(src, "/// `mpc.hierarchy_margin`.");
    let _ = writeln!(
        src,
        "pub const HIERARCHY_MARGIN: f64 = {:?};",
        scenario.mpc.condense.hierarchy_margin
    );
    let _ = writeln!(src, "/// `mpc.hierarchy` and `mpc.hierarchy_penalty`.");
    let _ = writeln!(
        src,
        "pub fn hierarchy<T: Real>() -> HierarchyMode<T> {{\n    {hierarchy}\n}}"
    );
    Ok(src)
}

/// The paper scenario's nominal in f64 as Rust source: `STAGES` rows of `WIDTH` numbers.
fn nominal_table() -> String {
    let tasks = scorpio::paper_tasks::<f64>().expect("the paper's tasks are valid");
    let trajectory = scorpio::paper_trajectory::<f64>();
    let q0 = SVector::<f64, 8>::from(ScorpioReduced::PAPER_INITIAL);
    let mut generator = NominalGenerator::<f64, 8, 4, 4, 2>::new(q0, SVector::zeros());
    let stages_len = scorpio::SAMPLES + scorpio::np10::NP + 1;
    let mut stages = vec![NominalStage::<f64, 8, 4, 4, 2>::zeros(); stages_len];
    generator
        .fill_window(
            &scorpio::MODEL,
            &tasks,
            &trajectory,
            &NominalSettings::with_period(scorpio::DT),
            0,
            &mut stages,
        )
        .expect("the paper's nominal generates");
    let mut src = String::new();
    let _ = writeln!(
        src,
        "// Generated by build.rs from hmpc-core's f64 nominal of the paper scenario."
    );
    let _ = writeln!(
        src,
        "/// Numbers per stage: q (8), qd (8), gamma (4), constraint force (4)."
    );
    let _ = writeln!(src, "pub const WIDTH: usize = {WIDTH};");
    let _ = writeln!(src, "/// The stages, by sample index.");
    let _ = writeln!(src, "pub const STAGES: [[f64; WIDTH]; {stages_len}] = [");
    for s in &stages {
        let mut row: Vec<f64> = Vec::with_capacity(WIDTH);
        row.extend(s.q.iter());
        row.extend(s.qd.iter());
        row.extend(s.gamma.iter());
        row.extend(s.constraint_force.iter());
        assert_eq!(row.len(), WIDTH);
        let cells: Vec<String> = row.iter().map(|v| format!("{v:?}")).collect();
        let _ = writeln!(src, "    [{}],", cells.join(", "));
    }
    let _ = writeln!(src, "];");
    src
}

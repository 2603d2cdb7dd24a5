//! `hmpc model`: print a robot model's dynamics, kinematics and constraints at a state.
//!
//! ```text
//! hmpc model --robot scorpio|scorpio-reduced|panda (--at NAME | --q v1,v2,..) [--qd v1,..]
//!            [--tau v1,..] [--json]
//! ```
//!
//! Prints `mass_matrix`, `bias`, `constraint_jacobian`, `constraint_bias` (`J̇_c q̇`),
//! `loop_residual` and, per task frame, `tasks.<name>.position` and `.jacobian`. With `--tau`
//! it adds the tree's forward dynamics `q̈ = M⁻¹(τ − b)` and its exact derivatives
//! `forward_dynamics_dq`, `forward_dynamics_dqd` (row i is `q̈_i`). `--json` prints one JSON object
//! with those keys plus `robot`, `q`, `qd` and `joint_names`. Matrices are arrays of rows.

use hmpc_core::derivatives::{
    forward_dynamics_derivatives, DynamicsWorkspace, ForwardDynamicsDerivatives,
};
use hmpc_core::model::{FrameKinematics, RobotModel};
use hmpc_core::models::{Panda, Scorpio, ScorpioReduced};
use nalgebra::{SMatrix, SVector};
use serde_json::{json, Map, Value};
use std::process::ExitCode;

/// The robots of `--robot`: the generated models of `hmpc_core::models`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Robot {
    /// Scorpio, 11 joints (7 actuated, two parallelograms).
    Scorpio,
    /// Scorpio with a rigid wrist, 8 joints (the paper's §IV).
    ScorpioReduced,
    /// The Franka Emika Panda, 7 joints (fingers locked).
    Panda,
}

/// Arguments of `hmpc model`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Robot model.
    #[arg(long, value_enum)]
    pub robot: Robot,
    /// A named configuration of the model (`paper-initial` for Scorpio, `ready` for the Panda).
    #[arg(long, conflicts_with = "q", required_unless_present = "q")]
    pub at: Option<String>,
    /// Joint positions, comma-separated, one per tree joint (rad).
    #[arg(long, allow_hyphen_values = true)]
    pub q: Option<String>,
    /// Joint velocities, comma-separated (rad/s); zero when absent.
    #[arg(long, allow_hyphen_values = true)]
    pub qd: Option<String>,
    /// Joint torques, one per tree joint (N m): adds forward dynamics and its derivatives.
    #[arg(long, allow_hyphen_values = true)]
    pub tau: Option<String>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs `hmpc model`.
pub fn run(args: Args) -> ExitCode {
    let result = match args.robot {
        Robot::Scorpio => evaluate(&Scorpio, &Scorpio::CONFIGURATIONS, &args),
        Robot::ScorpioReduced => evaluate(&ScorpioReduced, &ScorpioReduced::CONFIGURATIONS, &args),
        Robot::Panda => evaluate(&Panda, &Panda::CONFIGURATIONS, &args),
    };
    let printed = result.and_then(|report| {
        if args.json {
            crate::outln!("{report}")
        } else {
            print_text(&report)
        }
    });
    match printed {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("hmpc model: error: {message}");
            ExitCode::FAILURE
        }
    }
}

/// Parses `--name v1,v2,..` into exactly `N` finite numbers.
pub fn parse_vector<const N: usize>(
    name: &str,
    text: &str,
    robot: &str,
) -> Result<[f64; N], String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != N {
        return Err(format!(
            "--{name}: expected {N} comma-separated values for {robot} (one per tree joint), got {}",
            parts.len()
        ));
    }
    let mut out = [0.0; N];
    for (k, (slot, part)) in out.iter_mut().zip(&parts).enumerate() {
        let value: f64 = part
            .parse()
            .map_err(|_| format!("--{name}: value {} ('{part}') is not a number", k + 1))?;
        if !value.is_finite() {
            return Err(format!(
                "--{name}: value {} ('{part}') is not finite",
                k + 1
            ));
        }
        *slot = value;
    }
    Ok(out)
}

fn rows<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> Value {
    Value::Array(
        (0..R)
            .map(|r| Value::Array((0..C).map(|c| json!(m[(r, c)])).collect()))
            .collect(),
    )
}

fn vector<const N: usize>(v: &SVector<f64, N>) -> Value {
    Value::Array(v.iter().map(|x| json!(x)).collect())
}

/// Evaluates every quantity of the report for one model.
fn evaluate<M, const NQ: usize, const NA: usize, const NC: usize>(
    model: &M,
    configurations: &[(&str, [f64; NQ])],
    args: &Args,
) -> Result<Value, String>
where
    M: RobotModel<NQ, NA, NC>,
{
    let robot = M::NAME;
    let q: [f64; NQ] = match (&args.at, &args.q) {
        (Some(name), _) => configurations
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, q)| *q)
            .ok_or_else(|| {
                let known: Vec<&str> = configurations.iter().map(|(n, _)| *n).collect();
                format!(
                    "--at: unknown configuration '{name}' for {robot} (known: {})",
                    known.join(", ")
                )
            })?,
        (None, Some(text)) => parse_vector("q", text, robot)?,
        (None, None) => return Err("give --at NAME or --q v1,v2,..".to_string()),
    };
    let qd = match &args.qd {
        Some(text) => parse_vector::<NQ>("qd", text, robot)?,
        None => [0.0; NQ],
    };
    let q = SVector::<f64, NQ>::from(q);
    let qd = SVector::<f64, NQ>::from(qd);

    let mut mass = SMatrix::<f64, NQ, NQ>::zeros();
    model.mass_matrix(&q, &mut mass);
    let mut bias = SVector::<f64, NQ>::zeros();
    model.bias(&q, &qd, &mut bias);
    let mut jc = SMatrix::<f64, NC, NQ>::zeros();
    model.constraint_jacobian(&q, &mut jc);
    let mut jc_bias = SVector::<f64, NC>::zeros();
    model.constraint_bias(&q, &qd, &mut jc_bias);
    let mut residual = SVector::<f64, NC>::zeros();
    model.loop_residual(&q, &mut residual);

    // A result that overflowed f64 is reported as such, not printed as `null`.
    let finite = |name: &str, values: &[f64]| -> Result<(), String> {
        match values.iter().position(|v| !v.is_finite()) {
            None => Ok(()),
            Some(i) => Err(format!(
                "{name}[{i}] is {} at this state: the numbers overflow f64",
                values[i]
            )),
        }
    };
    finite("mass_matrix", mass.as_slice())?;
    finite("bias", bias.as_slice())?;
    finite("constraint_jacobian", jc.as_slice())?;
    finite("constraint_bias", jc_bias.as_slice())?;
    finite("loop_residual", residual.as_slice())?;
    let mut tasks = Map::new();
    for (frame, name) in M::TASK_FRAMES.iter().enumerate() {
        let mut fk = FrameKinematics::<f64, NQ>::zeros();
        model
            .frame_kinematics(frame, &q, &qd, &mut fk)
            .map_err(|e| format!("task frame '{name}': {e:?}"))?;
        finite(&format!("tasks.{name}.position"), fk.position.as_slice())?;
        finite(&format!("tasks.{name}.jacobian"), fk.jacobian.as_slice())?;
        tasks.insert(
            (*name).to_string(),
            json!({ "position": [fk.position.x, fk.position.y, fk.position.z], "jacobian": rows(&fk.jacobian) }),
        );
    }

    let mut report = Map::new();
    report.insert("robot".into(), json!(robot));
    report.insert("joint_names".into(), json!(M::JOINT_NAMES.to_vec()));
    report.insert("q".into(), vector(&q));
    report.insert("qd".into(), vector(&qd));
    report.insert("mass_matrix".into(), rows(&mass));
    report.insert("bias".into(), vector(&bias));
    report.insert("constraint_jacobian".into(), rows(&jc));
    report.insert("constraint_bias".into(), vector(&jc_bias));
    report.insert("loop_residual".into(), vector(&residual));
    report.insert("tasks".into(), Value::Object(tasks));

    if let Some(text) = &args.tau {
        let tau = SVector::<f64, NQ>::from(parse_vector::<NQ>("tau", text, robot)?);
        let mut ws = DynamicsWorkspace::<f64, NQ, NC>::new();
        let mut out = ForwardDynamicsDerivatives::<f64, NQ>::new();
        forward_dynamics_derivatives(model, &q, &qd, &tau, &SVector::zeros(), &mut ws, &mut out)
            .map_err(|e| format!("forward dynamics: {e:?}"))?;
        finite("forward_dynamics", out.qdd.as_slice())?;
        finite("forward_dynamics_dq", out.dqdd_dq.as_slice())?;
        finite("forward_dynamics_dqd", out.dqdd_dqd.as_slice())?;
        report.insert("forward_dynamics".into(), vector(&out.qdd));
        report.insert("forward_dynamics_dq".into(), rows(&out.dqdd_dq));
        report.insert("forward_dynamics_dqd".into(), rows(&out.dqdd_dqd));
    }
    Ok(Value::Object(report))
}

fn format_numbers(v: &Value) -> String {
    match v {
        Value::Array(items) => items
            .iter()
            .map(|x| match x.as_f64() {
                Some(f) => format!("{f:>11.5}"),
                None => x.to_string(),
            })
            .collect::<Vec<_>>()
            .join(" "),
        other => other.to_string(),
    }
}

fn print_block(name: &str, v: &Value) -> Result<(), String> {
    match v {
        Value::Array(items) if items.first().is_some_and(Value::is_array) => {
            crate::outln!("{name}:")?;
            for row in items {
                crate::outln!("  {}", format_numbers(row))?;
            }
            Ok(())
        }
        Value::Array(_) => crate::outln!("{name}: {}", format_numbers(v)),
        other => crate::outln!("{name}: {other}"),
    }
}

fn print_text(report: &Value) -> Result<(), String> {
    let get = |k: &str| report.get(k).cloned().unwrap_or(Value::Null);
    crate::outln!("robot: {}", get("robot").as_str().unwrap_or("?"))?;
    crate::outln!("joint_names: {}", get("joint_names"))?;
    for key in [
        "q",
        "qd",
        "mass_matrix",
        "bias",
        "constraint_jacobian",
        "constraint_bias",
        "loop_residual",
    ] {
        print_block(key, &get(key))?;
    }
    if let Some(tasks) = report.get("tasks").and_then(Value::as_object) {
        for (name, task) in tasks {
            for field in ["position", "jacobian"] {
                print_block(
                    &format!("tasks.{name}.{field}"),
                    task.get(field).unwrap_or(&Value::Null),
                )?;
            }
        }
    }
    for key in [
        "forward_dynamics",
        "forward_dynamics_dq",
        "forward_dynamics_dqd",
    ] {
        if let Some(v) = report.get(key) {
            print_block(key, v)?;
        }
    }
    Ok(())
}

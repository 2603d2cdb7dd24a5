//! The side file (TOML): what a URDF cannot say — loop closures, actuation, task frames and
//! named configurations.
//!
//! ```toml
//! name = "scorpio-reduced"          # RobotModel::NAME
//! type_name = "ScorpioReduced"      # the generated unit struct
//! doc = "Rustdoc of the generated module and type."
//! urdf = "scorpio-reduced.urdf"     # relative to this file
//! gravity = 9.81                    # along -z of the root link (default 9.81)
//! actuated = ["yaw1", "pitch1"]     # URDF joint names, in the order of RobotModel::ACTUATED
//!
//! [locked]                          # joints held at a value (rad or m): merged like fixed ones
//! gripper_finger = 0.04
//!
//! [[loop]]                          # rows of R_frameᵀ (p_a − p_b) that must vanish
//! name = "parallelogram1"           # also LOOP_PARALLELOGRAM1, its first residual row
//! frame = "yaw1_link"
//! rows = ["x", "z"]
//! point_a = { link = "upper_arm_b", xyz = [-0.40, 0.0, 0.0] }
//! point_b = { link = "yaw1_link", xyz = [0.05, 0.0, -0.18] }
//!
//! [[task]]                          # a point whose position, Jacobian and J̇q̇ are generated
//! name = "elbow"                    # TASK_FRAMES entry, and the index constant ELBOW
//! link = "elbow_link"
//! xyz = [0.05, 0.0, 0.0]
//!
//! [configurations.paper-initial]    # the constant PAPER_INITIAL: [f64; NQ]
//! doc = "Its rustdoc."
//! q = { yaw1 = -1.37, pitch1 = 0.71 }   # every moving joint, by name (rad)
//! ```
//!
//! Links may be ones merged away by fixed joints: points are re-expressed in the body they
//! were merged into. The URDF's `<mimic>` joints become constraint rows after the loops'
//! (`q_f − k q_l − c = 0`, constant `MIMIC_<FOLLOWER>`). Every name is checked against the URDF and every number for finiteness;
//! unknown keys are errors.

use crate::error::GenError;
use crate::physical::check_finite;
use crate::tree::{LinkPlace, Tree};
use serde::Deserialize;
use std::collections::BTreeMap;

/// A point fixed to a URDF link: `xyz` in that link's frame.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Point {
    /// URDF link name.
    pub link: String,
    /// Offset in the link frame (m).
    pub xyz: [f64; 3],
}

/// One loop closure: `rows` of `R_frameᵀ (p_a − p_b)` must vanish.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Loop {
    /// Name, for documentation and messages.
    pub name: String,
    /// The link whose frame expresses the residual.
    pub frame: String,
    /// Which coordinates are constrained: a subset of `"x"`, `"y"`, `"z"`.
    pub rows: Vec<String>,
    /// The point on the cut body (the end of the tree branch).
    pub point_a: Point,
    /// The point it must meet.
    pub point_b: Point,
}

/// A task frame: a point on a link whose position, Jacobian and `J̇q̇` are generated.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Task {
    /// Name (`RobotModel::TASK_FRAMES`); also an upper-case index constant.
    pub name: String,
    /// URDF link name.
    pub link: String,
    /// Offset in the link frame (m).
    pub xyz: [f64; 3],
}

/// A named joint configuration, emitted as a constant.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Configuration {
    /// Rustdoc for the constant.
    pub doc: String,
    /// Every moving joint's value (rad), by URDF joint name.
    pub q: BTreeMap<String, f64>,
}

/// The whole side file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SideFile {
    /// `RobotModel::NAME`, e.g. `"scorpio-reduced"`.
    pub name: String,
    /// Name of the generated Rust type, e.g. `"ScorpioReduced"`.
    pub type_name: String,
    /// Rustdoc for the generated type.
    pub doc: String,
    /// The URDF, relative to the side file.
    pub urdf: String,
    /// Gravity along −z of the base (m/s²).
    #[serde(default = "standard_gravity")]
    pub gravity: f64,
    /// Actuated joints, by URDF name, in the order of `RobotModel::ACTUATED`.
    pub actuated: Vec<String>,
    /// Joints held at a value (rad or m), by URDF name: merged into their parent like fixed
    /// joints (a gripper held open, a wrist locked for a reduced model).
    #[serde(default)]
    pub locked: BTreeMap<String, f64>,
    /// Loop closures.
    #[serde(default, rename = "loop")]
    pub loops: Vec<Loop>,
    /// Task frames.
    #[serde(default, rename = "task")]
    pub tasks: Vec<Task>,
    /// Named configurations (`paper-initial` becomes `PAPER_INITIAL`).
    #[serde(default)]
    pub configurations: BTreeMap<String, Configuration>,
}

fn standard_gravity() -> f64 {
    9.81
}

/// A point resolved to a body: `xyz` in that body's frame.
#[derive(Clone, Debug)]
pub struct BodyPoint {
    /// Body index (`None`: the fixed base).
    pub body: Option<usize>,
    /// Offset in the body frame.
    pub xyz: [f64; 3],
}

/// A loop resolved against the tree.
#[derive(Clone, Debug)]
pub struct ResolvedLoop {
    /// Name.
    pub name: String,
    /// Frame of the residual: its body and the link frame's rotation in it.
    pub frame: LinkPlace,
    /// Row indices 0..3 into x, y, z.
    pub rows: Vec<usize>,
    /// First point.
    pub a: BodyPoint,
    /// Second point.
    pub b: BodyPoint,
}

/// A task resolved against the tree.
#[derive(Clone, Debug)]
pub struct ResolvedTask {
    /// Name.
    pub name: String,
    /// The point.
    pub point: BodyPoint,
}

/// Everything the emitter needs.
#[derive(Clone, Debug)]
pub struct Model {
    /// The tree.
    pub tree: Tree,
    /// The side file as read.
    pub side: SideFile,
    /// Indices into `q` of the actuated joints.
    pub actuated: Vec<usize>,
    /// Loops.
    pub loops: Vec<ResolvedLoop>,
    /// Tasks.
    pub tasks: Vec<ResolvedTask>,
    /// Named configurations.
    pub configurations: Vec<NamedConfiguration>,
}

impl Model {
    /// Constraint rows: the loops' rows, then one per mimic joint.
    pub fn constraint_rows(&self) -> usize {
        self.loops.iter().map(|l| l.rows.len()).sum::<usize>() + self.tree.mimics.len()
    }
}

/// A configuration resolved against the tree.
#[derive(Clone, Debug)]
pub struct NamedConfiguration {
    /// The side-file name, e.g. `paper-initial`.
    pub name: String,
    /// The constant's name, e.g. `PAPER_INITIAL`.
    pub constant: String,
    /// Its rustdoc.
    pub doc: String,
    /// Joint values in `q` order.
    pub q: Vec<f64>,
}

/// The 1-based line of the first occurrence of `needle` in `text`.
fn line_in(text: &str, needle: &str) -> String {
    text.lines()
        .position(|l| l.contains(needle))
        .map(|k| format!(" (line {})", k + 1))
        .unwrap_or_default()
}

/// Parses side-file text.
pub fn parse(text: &str, source: &str) -> Result<SideFile, GenError> {
    toml::from_str(text).map_err(|e| GenError::new(format!("{source}: {e}")))
}

fn is_rust_identifier(name: &str) -> bool {
    let mut chars = name.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic())
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// `paper-initial` → `PAPER_INITIAL`.
pub fn constant_name(name: &str) -> String {
    name.replace('-', "_").to_ascii_uppercase()
}

/// Checks the side file against the tree and resolves every name.
pub fn resolve(side: SideFile, tree: Tree, text: &str, source: &str) -> Result<Model, GenError> {
    if !is_rust_identifier(&side.type_name) {
        return Err(GenError::new(format!(
            "{source}: type_name '{}' is not a Rust identifier",
            side.type_name
        )));
    }
    check_finite(&[side.gravity], "gravity", source)?;
    let joint_index = |name: &str| tree.bodies.iter().position(|b| b.joint == name);
    let resolve_point = |p: &Point, what: &str| -> Result<BodyPoint, GenError> {
        let at = format!(
            "{source}: {what}{}",
            line_in(text, &format!("\"{}\"", p.link))
        );
        check_finite(&p.xyz, "xyz", &at)?;
        let place = tree
            .links
            .get(&p.link)
            .ok_or_else(|| GenError::new(format!("{at}: link '{}' is not in the URDF", p.link)))?;
        let mut xyz = place.pos;
        for (r, out) in xyz.iter_mut().enumerate() {
            *out += (0..3).map(|k| place.rot[r][k] * p.xyz[k]).sum::<f64>();
        }
        Ok(BodyPoint {
            body: place.body,
            xyz,
        })
    };

    let mut actuated = Vec::new();
    for name in &side.actuated {
        let k = joint_index(name).ok_or_else(|| {
            GenError::new(format!(
                "{source}: actuated joint '{name}'{} is not a moving joint of the URDF",
                line_in(text, &format!("\"{name}\""))
            ))
        })?;
        if actuated.contains(&k) {
            return Err(GenError::new(format!(
                "{source}: actuated joint '{name}' is listed twice"
            )));
        }
        actuated.push(k);
    }

    let mut loops = Vec::new();
    for l in &side.loops {
        let what = format!("loop '{}'", l.name);
        let frame = tree.links.get(&l.frame).cloned().ok_or_else(|| {
            GenError::new(format!(
                "{source}: {what}{}: frame '{}' is not a link of the URDF",
                line_in(text, &format!("\"{}\"", l.frame)),
                l.frame
            ))
        })?;
        let mut rows = Vec::new();
        for r in &l.rows {
            let k = match r.as_str() {
                "x" => 0,
                "y" => 1,
                "z" => 2,
                other => {
                    return Err(GenError::new(format!(
                        "{source}: {what}: row '{other}' is not one of x, y, z"
                    )))
                }
            };
            if rows.contains(&k) {
                return Err(GenError::new(format!(
                    "{source}: {what}: row '{r}' is listed twice"
                )));
            }
            rows.push(k);
        }
        loops.push(ResolvedLoop {
            name: l.name.clone(),
            frame,
            rows,
            a: resolve_point(&l.point_a, &format!("{what} point_a"))?,
            b: resolve_point(&l.point_b, &format!("{what} point_b"))?,
        });
    }

    let mut tasks = Vec::new();
    for t in &side.tasks {
        if !is_rust_identifier(&t.name) || tasks.iter().any(|r: &ResolvedTask| r.name == t.name) {
            return Err(GenError::new(format!(
                "{source}: task '{}' must be a unique identifier",
                t.name
            )));
        }
        tasks.push(ResolvedTask {
            name: t.name.clone(),
            point: resolve_point(
                &Point {
                    link: t.link.clone(),
                    xyz: t.xyz,
                },
                &format!("task '{}'", t.name),
            )?,
        });
    }

    let mut configurations = Vec::new();
    for (name, config) in &side.configurations {
        let at = format!("{source}: configuration '{name}'");
        let mut values = vec![f64::NAN; tree.bodies.len()];
        for (joint, value) in &config.q {
            if side.locked.contains_key(joint) {
                return Err(GenError::new(format!(
                    "{at}: '{joint}'{} is locked: give the moving joints only",
                    line_in(text, &format!("{joint} ="))
                )));
            }
            let k = joint_index(joint).ok_or_else(|| {
                GenError::new(format!(
                    "{at}: '{joint}'{} is not a moving joint of the URDF",
                    line_in(text, &format!("{joint} ="))
                ))
            })?;
            check_finite(&[*value], &format!("joint '{joint}'"), &at)?;
            values[k] = *value;
        }
        if let Some(missing) = tree
            .bodies
            .iter()
            .zip(&values)
            .find(|(_, v)| v.is_nan())
            .map(|(b, _)| b.joint.clone())
        {
            return Err(GenError::new(format!(
                "{at}: joint '{missing}' has no value"
            )));
        }
        for m in &tree.mimics {
            let residual = values[m.follower] - (m.multiplier * values[m.leader] + m.offset);
            if residual.abs() > 1e-9 {
                return Err(GenError::new(format!(
                    "{at}: joint '{}' breaks its mimic of '{}' by {residual:e}",
                    tree.bodies[m.follower].joint, tree.bodies[m.leader].joint
                )));
            }
        }
        let constant = constant_name(name);
        if !is_rust_identifier(&constant) {
            return Err(GenError::new(format!(
                "{at}: name is not usable as a constant"
            )));
        }
        configurations.push(NamedConfiguration {
            name: name.clone(),
            constant,
            doc: config.doc.clone(),
            q: values,
        });
    }

    Ok(Model {
        tree,
        side,
        actuated,
        loops,
        tasks,
        configurations,
    })
}

//! The URDF as a validated tree of moving bodies, with fixed (and locked) joints merged into
//! their parents.

use crate::error::GenError;
use crate::geom::{self, Mat3, Vec3};
use crate::physical;
use crate::xml::Lines;
use std::collections::{BTreeMap, HashMap};

/// How a joint moves its body.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis by `q` (rad); URDF `revolute` and `continuous`.
    Revolute,
    /// Translation along the axis by `q` (m); URDF `prismatic`.
    Prismatic,
}

/// How a joint axis is oriented in its child frame; principal axes get exact rotations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AxisKind {
    /// Along ±x (0), ±y (1) or ±z (2); `sign` is ±1.
    Principal {
        /// 0, 1 or 2.
        index: usize,
        /// +1.0 or -1.0.
        sign: f64,
    },
    /// Any other unit vector.
    General(Vec3),
}

/// A joint's URDF limits, with "none given" made explicit as an infinity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Lowest position (rad or m); `-∞` for a continuous joint or where the URDF gives none.
    pub lower: f64,
    /// Highest position; `+∞` likewise.
    pub upper: f64,
    /// Effort (N·m or N); `+∞` where the URDF gives none (no `<limit>`, or `effort="0"`).
    pub effort: f64,
    /// Speed (rad/s or m/s); `+∞` where the URDF gives none.
    pub velocity: f64,
}

impl Limits {
    /// The limits of `joint` as its URDF states them.
    fn of(joint: &urdf_rs::Joint) -> Self {
        let l = &joint.limit;
        let bounded =
            !matches!(joint.joint_type, urdf_rs::JointType::Continuous) && l.lower < l.upper;
        let given = |v: f64| if v > 0.0 { v } else { f64::INFINITY };
        Self {
            lower: if bounded { l.lower } else { f64::NEG_INFINITY },
            upper: if bounded { l.upper } else { f64::INFINITY },
            effort: given(l.effort),
            velocity: given(l.velocity),
        }
    }
}

/// A rigid body that moves with one joint (fixed-jointed links already merged in).
#[derive(Clone, Debug)]
pub struct Body {
    /// URDF name of the joint that moves this body (the name of `q[index]`).
    pub joint: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// The joint's URDF limits.
    pub limits: Limits,
    /// URDF name of the link that defines this body's frame.
    pub link: String,
    /// Parent body (`None`: the fixed base).
    pub parent: Option<usize>,
    /// Rotation from the parent body frame to the joint frame at `q = 0`.
    pub origin_rot: Mat3,
    /// Joint origin in the parent body frame (for a prismatic joint: the body origin at `q = 0`).
    pub origin_pos: Vec3,
    /// Unit joint axis in the joint (= this body's) frame.
    pub axis: Vec3,
    /// Mass of the body and everything fixed to it (kg).
    pub mass: f64,
    /// Centre of mass in the body frame (m).
    pub com: Vec3,
    /// Rotational inertia about the centre of mass, body frame (kg m²).
    pub inertia: Mat3,
}

impl Body {
    /// The axis, classified for code generation.
    pub fn axis_kind(&self) -> AxisKind {
        for index in 0..3 {
            let others_zero = (0..3).all(|k| k == index || self.axis[k] == 0.0);
            if others_zero && self.axis[index].abs() == 1.0 {
                return AxisKind::Principal {
                    index,
                    sign: self.axis[index],
                };
            }
        }
        AxisKind::General(self.axis)
    }
}

/// Where a URDF link sits: in which body, and its frame's pose in that body's frame.
#[derive(Clone, Debug)]
pub struct LinkPlace {
    /// Body index, or `None` for the fixed base.
    pub body: Option<usize>,
    /// Rotation of the link frame in the body frame.
    pub rot: Mat3,
    /// Origin of the link frame in the body frame.
    pub pos: Vec3,
}

/// The whole tree.
#[derive(Clone, Debug)]
pub struct Tree {
    /// URDF robot name.
    pub name: String,
    /// Moving bodies in depth-first order; `bodies[k]` is moved by `q[k]`.
    pub bodies: Vec<Body>,
    /// Every URDF link by name.
    pub links: HashMap<String, LinkPlace>,
    /// The URDF's mimic joints, as constraint rows.
    pub mimics: Vec<MimicRow>,
}

impl Tree {
    /// Whether joint `j` moves body `b` (j is `b` or one of its ancestors).
    pub fn moves(&self, j: usize, b: Option<usize>) -> bool {
        let mut cursor = b;
        while let Some(k) = cursor {
            if k == j {
                return true;
            }
            cursor = self.bodies[k].parent;
        }
        false
    }

    /// The body chain from the root to `b`, inclusive.
    pub fn chain(&self, b: Option<usize>) -> Vec<usize> {
        let mut out = Vec::new();
        let mut cursor = b;
        while let Some(k) = cursor {
            out.push(k);
            cursor = self.bodies[k].parent;
        }
        out.reverse();
        out
    }
}

/// A URDF `<mimic>` between two moving joints: the holonomic constraint
/// `q[follower] = multiplier · q[leader] + offset`, emitted as a constraint row.
#[derive(Clone, Debug, PartialEq)]
pub struct MimicRow {
    /// Body index of the mimicking joint.
    pub follower: usize,
    /// Body index of the joint it follows.
    pub leader: usize,
    /// `k` in `q_f = k q_l + c` (URDF default 1).
    pub multiplier: f64,
    /// `c` in `q_f = k q_l + c` (URDF default 0).
    pub offset: f64,
}

/// Parses and validates URDF text (`source` names the file in messages). Joints named in
/// `locked` become fixed at the given value (rad or m), as if the URDF said `type="fixed"`
/// with that joint motion folded into the origin.
pub fn parse(text: &str, source: &str, locked: &BTreeMap<String, f64>) -> Result<Tree, GenError> {
    let lines = Lines::parse(text, source)?;
    let robot = urdf_rs::read_from_string(text)
        .map_err(|e| GenError::new(format!("{source}: not a readable URDF: {e}")))?;

    let mut link_index: HashMap<&str, usize> = HashMap::new();
    for (k, link) in robot.links.iter().enumerate() {
        let at = format!(
            "{source}: link '{}'{}",
            link.name,
            lines.at("link", &link.name)
        );
        if link_index.insert(link.name.as_str(), k).is_some() {
            return Err(GenError::new(format!(
                "{source}: link '{}'{}: defined twice",
                link.name,
                lines.at_occurrence("link", &link.name, 1)
            )));
        }
        let i = &link.inertial;
        physical::check_offset(&i.origin.xyz.0, "inertial origin xyz", &at)?;
        physical::check_finite(&i.origin.rpy.0, "inertial origin rpy", &at)?;
        let t = &i.inertia;
        let inertia = [
            [t.ixx, t.ixy, t.ixz],
            [t.ixy, t.iyy, t.iyz],
            [t.ixz, t.iyz, t.izz],
        ];
        physical::check_inertial(i.mass.value, &inertia, &at)?;
    }

    // Parent joint of every link, with validation of each joint.
    let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    let mut joint_names: HashMap<&str, usize> = HashMap::new();
    for (j, joint) in robot.joints.iter().enumerate() {
        let at = format!(
            "{source}: joint '{}'{}",
            joint.name,
            lines.at("joint", &joint.name)
        );
        if joint_names.insert(joint.name.as_str(), j).is_some() {
            return Err(GenError::new(format!(
                "{source}: joint '{}'{}: defined twice",
                joint.name,
                lines.at_occurrence("joint", &joint.name, 1)
            )));
        }
        use urdf_rs::JointType as T;
        match joint.joint_type {
            T::Revolute | T::Continuous | T::Prismatic | T::Fixed => {}
            ref other => {
                return Err(GenError::new(format!(
                "{at}: unsupported joint type {other:?} (supported: revolute, continuous, prismatic, fixed)"
            )))
            }
        }
        physical::check_offset(&joint.origin.xyz.0, "origin xyz", &at)?;
        physical::check_finite(&joint.origin.rpy.0, "origin rpy", &at)?;
        physical::check_finite(&joint.axis.xyz.0, "axis xyz", &at)?;
        let parent = *link_index.get(joint.parent.link.as_str()).ok_or_else(|| {
            GenError::new(format!(
                "{at}: parent link '{}' is not defined",
                joint.parent.link
            ))
        })?;
        let child = *link_index.get(joint.child.link.as_str()).ok_or_else(|| {
            GenError::new(format!(
                "{at}: child link '{}' is not defined",
                joint.child.link
            ))
        })?;
        if let Some(previous) = parent_joint[child] {
            return Err(GenError::new(format!(
                "{at}: link '{}' already has parent joint '{}'",
                joint.child.link, robot.joints[previous].name
            )));
        }
        parent_joint[child] = Some(j);
        children[parent].push(j);
    }
    for (name, value) in locked {
        let joint = joint_names
            .get(name.as_str())
            .map(|&j| &robot.joints[j])
            .filter(|j| !matches!(j.joint_type, urdf_rs::JointType::Fixed))
            .ok_or_else(|| {
                GenError::new(format!(
                    "{source}: locked joint '{name}' is not a moving joint of the URDF"
                ))
            })?;
        check_lock(joint, *value, source, &lines)?;
    }

    let roots: Vec<usize> = (0..robot.links.len())
        .filter(|&k| parent_joint[k].is_none())
        .collect();
    let root = match roots.as_slice() {
        [root] => *root,
        [] => {
            return Err(GenError::new(format!(
                "{source}: no root link (every link has a parent joint: the joints form a loop)"
            )))
        }
        [first, second, ..] => {
            let (a, b) = (&robot.links[*first].name, &robot.links[*second].name);
            return Err(GenError::new(format!(
                "{source}: second root: links '{a}'{} and '{b}'{} both have no parent joint",
                lines.at("link", a),
                lines.at("link", b)
            )));
        }
    };

    // Depth-first walk in file order: moving joints become bodies, fixed ones merge.
    let mut walk = Walk {
        robot: &robot,
        lines: &lines,
        source,
        locked,
        children: &children,
        link_index: &link_index,
        tree: Tree {
            name: robot.name.clone(),
            bodies: Vec::new(),
            links: HashMap::new(),
            mimics: Vec::new(),
        },
        pending_inertia: Vec::new(),
    };
    let root_place = LinkPlace {
        body: None,
        rot: geom::identity(),
        pos: [0.0; 3],
    };
    walk.tree
        .links
        .insert(robot.links[root].name.clone(), root_place.clone());
    walk.visit(root, &root_place)?;
    let Walk {
        mut tree,
        pending_inertia,
        ..
    } = walk;
    // Links never reached hang off a loop of joints with no root.
    if let Some(lost) = robot
        .links
        .iter()
        .find(|l| !tree.links.contains_key(&l.name))
    {
        return Err(GenError::new(format!(
            "{source}: link '{}'{} is not connected to the root '{}'",
            lost.name,
            lines.at("link", &lost.name),
            robot.links[root].name
        )));
    }

    for (body, mass, com, inertia) in pending_inertia {
        if let Some(b) = body {
            merge_inertia(&mut tree.bodies[b], mass, com, inertia);
        }
    }
    tree.mimics = mimic_rows(&robot, &tree, locked, source, &lines)?;
    if tree.bodies.is_empty() {
        return Err(GenError::new(format!(
            "{source}: the robot has no moving joint (all are fixed or locked)"
        )));
    }
    if tree
        .bodies
        .iter()
        .all(|b| b.mass == 0.0 && b.inertia == [[0.0; 3]; 3])
    {
        return Err(GenError::new(format!(
            "{source}: the robot has no mass: every link that a moving joint carries is massless, without inertia"
        )));
    }
    check_mass_matrix(&tree, source, &lines)?;
    Ok(tree)
}

/// `RobotModel` promises a positive definite `M(q)`: refuse a tree whose `M` is singular at
/// the zero configuration or at two generic ones (a joint that carries no mass or inertia
/// along its motion), naming the joint.
fn check_mass_matrix(tree: &Tree, source: &str, lines: &Lines) -> Result<(), GenError> {
    let n = tree.bodies.len();
    let generic = |phase: f64| -> Vec<f64> {
        (0..n)
            .map(|k| 0.9 * ((k as f64 + 1.0) * phase).sin())
            .collect()
    };
    for q in [vec![0.0; n], generic(1.3), generic(2.9)] {
        let m = crate::numeric::mass_matrix(tree, &q);
        if let Some((k, pivot)) = crate::numeric::first_singular_pivot(&m) {
            let b = &tree.bodies[k];
            return Err(GenError::new(format!(
                "{source}: joint '{}'{}: the mass matrix is singular (Cholesky pivot {pivot:e} at q = {q:?}): \
                 the links it moves have no mass or inertia along its motion (link '{}' and its children)",
                b.joint,
                lines.at("joint", &b.joint),
                b.link
            )));
        }
    }
    Ok(())
}

/// A locked value must be finite and inside the joint's URDF limits (when it has any).
fn check_lock(
    joint: &urdf_rs::Joint,
    value: f64,
    source: &str,
    lines: &Lines,
) -> Result<(), GenError> {
    let at = format!(
        "{source}: locked joint '{}'{}",
        joint.name,
        lines.at("joint", &joint.name)
    );
    physical::check_finite(&[value], "value", &at)?;
    let limits = Limits::of(joint);
    if !(limits.lower..=limits.upper).contains(&value) {
        return Err(GenError::new(format!(
            "{at}: value {value} is outside its limits [{}, {}]",
            limits.lower, limits.upper
        )));
    }
    Ok(())
}

/// The URDF's `<mimic>` tags as constraint rows between moving joints. A mimic whose two
/// joints are both locked must hold at the locked values; one locked and one moving would
/// fix the moving one, so it is refused (lock both).
fn mimic_rows(
    robot: &urdf_rs::Robot,
    tree: &Tree,
    locked: &BTreeMap<String, f64>,
    source: &str,
    lines: &Lines,
) -> Result<Vec<MimicRow>, GenError> {
    let body_of = |name: &str| tree.bodies.iter().position(|b| b.joint == name);
    let mut rows = Vec::new();
    for joint in &robot.joints {
        let Some(mimic) = &joint.mimic else { continue };
        let at = format!(
            "{source}: joint '{}'{}: mimic of '{}'",
            joint.name,
            lines.at("joint", &joint.name),
            mimic.joint
        );
        let multiplier = mimic.multiplier.unwrap_or(1.0);
        let offset = mimic.offset.unwrap_or(0.0);
        physical::check_finite(&[multiplier, offset], "multiplier and offset", &at)?;
        let leader = robot
            .joints
            .iter()
            .find(|j| j.name == mimic.joint)
            .ok_or_else(|| GenError::new(format!("{at}: no joint '{}'", mimic.joint)))?;
        if leader.name == joint.name {
            return Err(GenError::new(format!("{at}: a joint cannot mimic itself")));
        }
        let moving = |j: &urdf_rs::Joint| !matches!(j.joint_type, urdf_rs::JointType::Fixed);
        if !moving(joint) || !moving(leader) {
            return Err(GenError::new(format!(
                "{at}: both joints of a mimic must be moving (revolute, continuous or prismatic)"
            )));
        }
        match (locked.get(&joint.name), locked.get(&leader.name)) {
            (Some(f), Some(l)) => {
                let residual = f - (multiplier * l + offset);
                if residual.abs() > 1e-12 * (1.0 + f.abs()) {
                    return Err(GenError::new(format!(
                        "{at}: the locked values break the mimic ({f} != {multiplier} * {l} + {offset})"
                    )));
                }
            }
            (None, None) => {
                let (Some(follower), Some(leader)) = (body_of(&joint.name), body_of(&leader.name))
                else {
                    return Err(GenError::new(format!(
                        "{at}: a joint of the mimic is not in the tree"
                    )));
                };
                rows.push(MimicRow {
                    follower,
                    leader,
                    multiplier,
                    offset,
                });
            }
            _ => {
                return Err(GenError::new(format!(
                    "{at}: one of its joints is locked and the other is not (lock both, at values that satisfy the mimic)"
                )))
            }
        }
    }
    Ok(rows)
}

type Piece = (Option<usize>, f64, Vec3, Mat3);

struct Walk<'a> {
    robot: &'a urdf_rs::Robot,
    lines: &'a Lines,
    source: &'a str,
    locked: &'a BTreeMap<String, f64>,
    children: &'a [Vec<usize>],
    link_index: &'a HashMap<&'a str, usize>,
    tree: Tree,
    pending_inertia: Vec<Piece>,
}

impl Walk<'_> {
    /// Records `link`'s inertia, then places its children (bodies are created in preorder).
    fn visit(&mut self, link: usize, place: &LinkPlace) -> Result<(), GenError> {
        let inertial = &self.robot.links[link].inertial;
        let in_rot = geom::rpy(inertial.origin.rpy.0);
        let t = &inertial.inertia;
        let local = [
            [t.ixx, t.ixy, t.ixz],
            [t.ixy, t.iyy, t.iyz],
            [t.ixz, t.iyz, t.izz],
        ];
        let to_body = geom::mul(&place.rot, &in_rot);
        let inertia = geom::mul(&geom::mul(&to_body, &local), &geom::transpose(&to_body));
        let com = geom::add(
            &place.pos,
            &geom::mat_vec(&place.rot, &inertial.origin.xyz.0),
        );
        self.pending_inertia
            .push((place.body, inertial.mass.value, com, inertia));

        for &j in &self.children[link] {
            let joint = &self.robot.joints[j];
            let child = self.link_index[joint.child.link.as_str()];
            let rot = geom::rpy(joint.origin.rpy.0);
            let body_rot = geom::mul(&place.rot, &rot);
            let body_pos = geom::add(&place.pos, &geom::mat_vec(&place.rot, &joint.origin.xyz.0));
            let axis = joint.axis.xyz.0;
            let norm = geom::norm(&axis);
            let moving = !matches!(joint.joint_type, urdf_rs::JointType::Fixed);
            if moving && norm < 1e-9 {
                return Err(GenError::new(format!(
                    "{}: joint '{}'{}: axis is zero",
                    self.source,
                    joint.name,
                    self.lines.at("joint", &joint.name)
                )));
            }
            let axis = geom::scale(&axis, 1.0 / norm);
            let kind = if matches!(joint.joint_type, urdf_rs::JointType::Prismatic) {
                JointKind::Prismatic
            } else {
                JointKind::Revolute
            };
            let child_place = if !moving {
                LinkPlace {
                    body: place.body,
                    rot: body_rot,
                    pos: body_pos,
                }
            } else if let Some(&value) = self.locked.get(&joint.name) {
                // The joint's motion at `value`, folded into a fixed origin.
                match kind {
                    JointKind::Revolute => LinkPlace {
                        body: place.body,
                        rot: geom::mul(&body_rot, &geom::axis_rotation(&axis, value)),
                        pos: body_pos,
                    },
                    JointKind::Prismatic => LinkPlace {
                        body: place.body,
                        rot: body_rot,
                        pos: geom::add(
                            &body_pos,
                            &geom::mat_vec(&body_rot, &geom::scale(&axis, value)),
                        ),
                    },
                }
            } else {
                self.tree.bodies.push(Body {
                    joint: joint.name.clone(),
                    kind,
                    limits: Limits::of(joint),
                    link: joint.child.link.clone(),
                    parent: place.body,
                    origin_rot: body_rot,
                    origin_pos: body_pos,
                    axis,
                    mass: 0.0,
                    com: [0.0; 3],
                    inertia: [[0.0; 3]; 3],
                });
                LinkPlace {
                    body: Some(self.tree.bodies.len() - 1),
                    rot: geom::identity(),
                    pos: [0.0; 3],
                }
            };
            self.tree
                .links
                .insert(self.robot.links[child].name.clone(), child_place.clone());
            self.visit(child, &child_place)?;
        }
        Ok(())
    }
}

/// Adds a rigid piece (mass, centre of mass and inertia about it, body frame) to a body.
///
/// A massless piece still adds its rotational inertia (a flywheel, or a link whose mass the
/// URDF puts elsewhere); its centre of mass does not matter, as it carries no first moment.
pub fn merge_inertia(body: &mut Body, mass: f64, com: Vec3, inertia: Mat3) {
    let empty = body.mass == 0.0 && body.inertia == [[0.0; 3]; 3];
    if mass == 0.0 && inertia == [[0.0; 3]; 3] {
        return;
    }
    if empty {
        body.mass = mass;
        body.com = com;
        body.inertia = inertia;
        return;
    }
    let total = body.mass + mass;
    let new_com = if mass == 0.0 {
        body.com
    } else if body.mass == 0.0 {
        com
    } else {
        geom::scale(
            &geom::add(&geom::scale(&body.com, body.mass), &geom::scale(&com, mass)),
            1.0 / total,
        )
    };
    // Parallel-axis shift of each piece to the new centre of mass.
    let shifted = |m: f64, c: &Vec3, i: &Mat3| {
        let d = geom::sub(c, &new_com);
        let dd = geom::dot(&d, &d);
        let mut out = *i;
        for r in 0..3 {
            for k in 0..3 {
                let delta = if r == k { dd } else { 0.0 };
                out[r][k] += m * (delta - d[r] * d[k]);
            }
        }
        out
    };
    let a = shifted(body.mass, &body.com, &body.inertia);
    let b = shifted(mass, &com, &inertia);
    for r in 0..3 {
        for k in 0..3 {
            body.inertia[r][k] = a[r][k] + b[r][k];
        }
    }
    body.mass = total;
    body.com = new_com;
}

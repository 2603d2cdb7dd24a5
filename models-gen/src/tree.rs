//! The URDF as a validated tree of moving bodies, with fixed joints merged into their parents.

use crate::error::GenError;
use crate::geom::{self, Mat3, Vec3};
use std::collections::HashMap;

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

/// A rigid body that moves with one revolute joint (fixed-jointed links already merged in).
#[derive(Clone, Debug)]
pub struct Body {
    /// URDF name of the joint that moves this body (the name of `q[index]`).
    pub joint: String,
    /// URDF name of the link that defines this body's frame.
    pub link: String,
    /// Parent body (`None`: the fixed base).
    pub parent: Option<usize>,
    /// Rotation from the parent body frame to the joint frame at `q = 0`.
    pub origin_rot: Mat3,
    /// Joint origin in the parent body frame.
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

/// The 1-based line of the first `<tag ...>` element carrying `name="value"`, if found.
pub fn line_of(text: &str, tag: &str, name: &str) -> Option<usize> {
    let open = format!("<{tag}");
    let quoted = [format!("name=\"{name}\""), format!("name='{name}'")];
    let mut in_tag = false;
    for (k, line) in text.lines().enumerate() {
        if line.contains(&open) {
            in_tag = true;
        }
        if in_tag && quoted.iter().any(|q| line.contains(q.as_str())) {
            return Some(k + 1);
        }
        if line.contains('>') {
            in_tag = false;
        }
    }
    None
}

fn at_line(text: &str, tag: &str, name: &str) -> String {
    match line_of(text, tag, name) {
        Some(line) => format!(" (line {line})"),
        None => String::new(),
    }
}

fn check_finite(values: &[f64], what: &str, where_: &str) -> Result<(), GenError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(GenError::new(format!(
            "{where_}: {what} has a non-finite number {values:?}"
        )))
    }
}

/// Parses and validates URDF text (`source` names the file in messages).
pub fn parse(text: &str, source: &str) -> Result<Tree, GenError> {
    let robot = urdf_rs::read_from_string(text)
        .map_err(|e| GenError::new(format!("{source}: not a readable URDF: {e}")))?;

    let mut link_index: HashMap<&str, usize> = HashMap::new();
    for (k, link) in robot.links.iter().enumerate() {
        let at = format!(
            "{source}: link '{}'{}",
            link.name,
            at_line(text, "link", &link.name)
        );
        if link_index.insert(link.name.as_str(), k).is_some() {
            return Err(GenError::new(format!("{at}: defined twice")));
        }
        let i = &link.inertial;
        check_finite(&[i.mass.value], "inertial mass", &at)?;
        check_finite(&i.origin.xyz.0, "inertial origin xyz", &at)?;
        check_finite(&i.origin.rpy.0, "inertial origin rpy", &at)?;
        let t = &i.inertia;
        check_finite(&[t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz], "inertia", &at)?;
        if i.mass.value < 0.0 {
            return Err(GenError::new(format!("{at}: negative mass")));
        }
    }

    // Parent joint of every link, with validation of each joint.
    let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    let mut joint_names: HashMap<&str, usize> = HashMap::new();
    for (j, joint) in robot.joints.iter().enumerate() {
        let at = format!(
            "{source}: joint '{}'{}",
            joint.name,
            at_line(text, "joint", &joint.name)
        );
        if joint_names.insert(joint.name.as_str(), j).is_some() {
            return Err(GenError::new(format!("{at}: defined twice")));
        }
        use urdf_rs::JointType as T;
        match joint.joint_type {
            T::Revolute | T::Continuous | T::Fixed => {}
            ref other => {
                return Err(GenError::new(format!(
                "{at}: unsupported joint type {other:?} (supported: revolute, continuous, fixed)"
            )))
            }
        }
        check_finite(&joint.origin.xyz.0, "origin xyz", &at)?;
        check_finite(&joint.origin.rpy.0, "origin rpy", &at)?;
        check_finite(&joint.axis.xyz.0, "axis xyz", &at)?;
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
                at_line(text, "link", a),
                at_line(text, "link", b)
            )));
        }
    };

    // Depth-first walk in file order: moving joints become bodies, fixed ones merge.
    let mut walk = Walk {
        robot: &robot,
        text,
        source,
        children: &children,
        link_index: &link_index,
        tree: Tree {
            name: robot.name.clone(),
            bodies: Vec::new(),
            links: HashMap::new(),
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
            at_line(text, "link", &lost.name),
            robot.links[root].name
        )));
    }

    for (body, mass, com, inertia) in pending_inertia {
        if let Some(b) = body {
            merge_inertia(&mut tree.bodies[b], mass, com, inertia);
        }
    }
    Ok(tree)
}

type Piece = (Option<usize>, f64, Vec3, Mat3);

struct Walk<'a> {
    robot: &'a urdf_rs::Robot,
    text: &'a str,
    source: &'a str,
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
            let child_place = if matches!(joint.joint_type, urdf_rs::JointType::Fixed) {
                LinkPlace {
                    body: place.body,
                    rot: body_rot,
                    pos: body_pos,
                }
            } else {
                let axis = joint.axis.xyz.0;
                let norm = geom::norm(&axis);
                if norm < 1e-9 {
                    return Err(GenError::new(format!(
                        "{}: joint '{}'{}: axis is zero",
                        self.source,
                        joint.name,
                        at_line(self.text, "joint", &joint.name)
                    )));
                }
                self.tree.bodies.push(Body {
                    joint: joint.name.clone(),
                    link: joint.child.link.clone(),
                    parent: place.body,
                    origin_rot: body_rot,
                    origin_pos: body_pos,
                    axis: geom::scale(&axis, 1.0 / norm),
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
fn merge_inertia(body: &mut Body, mass: f64, com: Vec3, inertia: Mat3) {
    let total = body.mass + mass;
    if mass <= 0.0 {
        return;
    }
    if body.mass <= 0.0 {
        body.mass = mass;
        body.com = com;
        body.inertia = inertia;
        return;
    }
    let new_com = geom::scale(
        &geom::add(&geom::scale(&body.com, body.mass), &geom::scale(&com, mass)),
        1.0 / total,
    );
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

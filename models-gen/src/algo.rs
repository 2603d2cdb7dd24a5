//! The rigid-body algorithms, run on [`Sym`] values so that running them emits their code.
//!
//! The recursive Newton–Euler algorithm ([`rnea_local`], for `b` and the inverse dynamics) works
//! in body coordinates, where inertias and joint axes are constants. Everything else (CRBA,
//! Jacobians, loop closures, `J̇q̇`) is expressed in the base frame ("world"): spatial motion vectors are
//! `(ω, v_O)` with `v_O` the velocity of the body point at the base origin, spatial forces are
//! `(n_O, f)` with the moment about the base origin. In that frame composite inertias are plain
//! sums and a joint's motion subspace is `S = (z, o × z)` for a revolute joint with axis `z`
//! through the point `o`, and `S = (0, z)` for a prismatic joint along `z`.

use crate::side::BodyPoint;
use crate::sym::{Emitter, Sym};
use crate::tree::{AxisKind, JointKind, Tree};

/// A symbolic 3-vector.
pub type V3 = [Sym; 3];
/// A symbolic 3×3 matrix, row-major.
pub type M3 = [[Sym; 3]; 3];

const AXES: [&str; 3] = ["x", "y", "z"];

/// `a + b`.
pub fn add(a: &V3, b: &V3) -> V3 {
    [&a[0] + &b[0], &a[1] + &b[1], &a[2] + &b[2]]
}

/// `a - b`.
pub fn sub(a: &V3, b: &V3) -> V3 {
    [&a[0] - &b[0], &a[1] - &b[1], &a[2] - &b[2]]
}

/// `a s`.
pub fn scale(a: &V3, s: &Sym) -> V3 {
    [&a[0] * s, &a[1] * s, &a[2] * s]
}

/// `a × b`.
pub fn cross(a: &V3, b: &V3) -> V3 {
    [
        &(&a[1] * &b[2]) - &(&a[2] * &b[1]),
        &(&a[2] * &b[0]) - &(&a[0] * &b[2]),
        &(&a[0] * &b[1]) - &(&a[1] * &b[0]),
    ]
}

/// `a · b`.
pub fn dot(a: &V3, b: &V3) -> Sym {
    &(&(&a[0] * &b[0]) + &(&a[1] * &b[1])) + &(&a[2] * &b[2])
}

/// `m v`.
pub fn mat_vec(m: &M3, v: &V3) -> V3 {
    [dot(&m[0], v), dot(&m[1], v), dot(&m[2], v)]
}

/// `mᵀ v`.
pub fn mat_t_vec(m: &M3, v: &V3) -> V3 {
    let col = |c: usize| [m[0][c].clone(), m[1][c].clone(), m[2][c].clone()];
    [dot(&col(0), v), dot(&col(1), v), dot(&col(2), v)]
}

/// `a b`.
pub fn mat_mat(a: &M3, b: &M3) -> M3 {
    let col = |c: usize| [b[0][c].clone(), b[1][c].clone(), b[2][c].clone()];
    let cols = [col(0), col(1), col(2)];
    let row = |r: usize| {
        [
            dot(&a[r], &cols[0]),
            dot(&a[r], &cols[1]),
            dot(&a[r], &cols[2]),
        ]
    };
    [row(0), row(1), row(2)]
}

/// A known vector.
pub fn num_v(v: &[f64; 3]) -> V3 {
    [Sym::num(v[0]), Sym::num(v[1]), Sym::num(v[2])]
}

/// A known matrix.
pub fn num_m(m: &[[f64; 3]; 3]) -> M3 {
    let row = |r: usize| num_v(&m[r]);
    [row(0), row(1), row(2)]
}

/// The zero vector.
pub fn zero_v() -> V3 {
    num_v(&[0.0; 3])
}

/// Binds each component to `{name}_x`, `{name}_y`, `{name}_z`.
pub fn bind_v(em: &mut Emitter, name: &str, v: &V3) -> V3 {
    [
        em.bind(&format!("{name}_x"), &v[0]),
        em.bind(&format!("{name}_y"), &v[1]),
        em.bind(&format!("{name}_z"), &v[2]),
    ]
}

fn bind_m(em: &mut Emitter, name: &str, m: &M3) -> M3 {
    let mut out = m.clone();
    for (r, row) in out.iter_mut().enumerate() {
        for (c, entry) in row.iter_mut().enumerate() {
            *entry = em.bind(&format!("{name}_{r}{c}"), &m[r][c]);
        }
    }
    out
}

/// Per-body world-frame placement.
pub struct Kinematics {
    /// Body-to-world rotation.
    pub rot: Vec<M3>,
    /// Body frame origin in the world (the joint origin for a revolute joint, moved along the
    /// axis by `q` for a prismatic one).
    pub pos: Vec<V3>,
    /// Angular part of the joint's motion subspace in the world: the unit axis `z` (revolute),
    /// or zero (prismatic).
    pub s_ang: Vec<V3>,
    /// Linear part of the motion subspace: `o × z` (revolute), or `z` (prismatic).
    pub s_lin: Vec<V3>,
}

/// Joint values read from the inputs and their sines and cosines.
pub struct Joints {
    /// `q[k]`.
    pub q: Vec<Sym>,
    /// `cos q[k]`.
    pub cos: Vec<Sym>,
    /// `sin q[k]`.
    pub sin: Vec<Sym>,
}

/// Reads `q` (and its trig functions, bound lazily: unused ones are removed); `seeded`: with
/// one derivative lane per joint.
pub fn read_joints(em: &mut Emitter, n: usize, seeded: bool) -> Joints {
    let q = read_vector(em, "q", n, seeded);
    let (sin, cos) = q
        .iter()
        .enumerate()
        .map(|(k, qk)| em.bind_sin_cos(&format!("s{k}"), &format!("c{k}"), qk))
        .unzip();
    Joints { q, cos, sin }
}

/// Reads an input vector called `name`; `seeded`: entry `k` in derivative lane `k`.
pub fn read_vector(em: &mut Emitter, name: &str, n: usize, seeded: bool) -> Vec<Sym> {
    (0..n)
        .map(|k| {
            let (var, expr) = (format!("{name}{k}"), format!("{name}[{k}]"));
            if seeded {
                em.input_seeded(&var, &expr, k, n)
            } else {
                em.input(&var, &expr)
            }
        })
        .collect()
}

/// The joint rotation `Rot(axis, q)`.
fn joint_rotation(em: &mut Emitter, kind: AxisKind, c: &Sym, s: &Sym, k: usize) -> M3 {
    let one = Sym::num(1.0);
    let zero = Sym::num(0.0);
    match kind {
        AxisKind::Principal { index, sign } => {
            let s = if sign < 0.0 { -s } else { s.clone() };
            let ns = -&s;
            let (c, z, o) = (c.clone(), zero.clone(), one.clone());
            match index {
                0 => [
                    [o, z.clone(), z.clone()],
                    [z.clone(), c.clone(), ns],
                    [z, s, c],
                ],
                1 => [
                    [c.clone(), z.clone(), s],
                    [z.clone(), o, z.clone()],
                    [ns, z, c],
                ],
                _ => [
                    [c.clone(), ns, z.clone()],
                    [s, c, z.clone()],
                    [z.clone(), z, o],
                ],
            }
        }
        AxisKind::General(a) => {
            // Rodrigues: c I + s [a]× + (1 − c) a aᵀ.
            let omc = em.bind(&format!("omc{k}"), &(&one - c));
            let mut m = num_m(&[[0.0; 3]; 3]);
            let skew = [[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]];
            for r in 0..3 {
                for col in 0..3 {
                    let diag = if r == col { c.clone() } else { zero.clone() };
                    let term = &(&diag + &(s * &Sym::num(skew[r][col])))
                        + &(&omc * &Sym::num(a[r] * a[col]));
                    m[r][col] = term;
                }
            }
            m
        }
    }
}

/// World placement of every body.
pub fn kinematics(em: &mut Emitter, tree: &Tree, joints: &Joints) -> Kinematics {
    let n = tree.bodies.len();
    let mut kin = Kinematics {
        rot: Vec::with_capacity(n),
        pos: Vec::with_capacity(n),
        s_ang: Vec::with_capacity(n),
        s_lin: Vec::with_capacity(n),
    };
    let identity = num_m(&crate::geom::identity());
    for (k, body) in tree.bodies.iter().enumerate() {
        let (parent_rot, parent_pos) = match body.parent {
            Some(p) => (kin.rot[p].clone(), kin.pos[p].clone()),
            None => (identity.clone(), zero_v()),
        };
        let joint_frame = bind_m(
            em,
            &format!("rj{k}"),
            &mat_mat(&parent_rot, &num_m(&body.origin_rot)),
        );
        let pos = bind_v(
            em,
            &format!("pos{k}"),
            &add(&parent_pos, &mat_vec(&parent_rot, &num_v(&body.origin_pos))),
        );
        let axis = bind_v(
            em,
            &format!("axis{k}"),
            &mat_vec(&joint_frame, &num_v(&body.axis)),
        );
        match body.kind {
            JointKind::Revolute => {
                let rj = joint_rotation(em, body.axis_kind(), &joints.cos[k], &joints.sin[k], k);
                let rot = bind_m(em, &format!("rot{k}"), &mat_mat(&joint_frame, &rj));
                let lin = bind_v(em, &format!("lin{k}"), &cross(&pos, &axis));
                kin.rot.push(rot);
                kin.pos.push(pos);
                kin.s_ang.push(axis);
                kin.s_lin.push(lin);
            }
            JointKind::Prismatic => {
                let moved = bind_v(
                    em,
                    &format!("slide{k}"),
                    &add(&pos, &scale(&axis, &joints.q[k])),
                );
                kin.rot.push(joint_frame);
                kin.pos.push(moved);
                kin.s_ang.push(zero_v());
                kin.s_lin.push(axis);
            }
        }
    }
    kin
}

/// Spatial motion vectors (velocity or acceleration) of every body.
pub struct Motion {
    /// Angular part.
    pub ang: Vec<V3>,
    /// Linear part (of the body point at the world origin).
    pub lin: Vec<V3>,
}

/// `v_k = v_parent + S_k q̇_k`.
pub fn velocities(em: &mut Emitter, tree: &Tree, kin: &Kinematics, qd: &[Sym]) -> Motion {
    let mut m = Motion {
        ang: Vec::new(),
        lin: Vec::new(),
    };
    for (k, body) in tree.bodies.iter().enumerate() {
        let (pa, pl) = match body.parent {
            Some(p) => (m.ang[p].clone(), m.lin[p].clone()),
            None => (zero_v(), zero_v()),
        };
        let ang = bind_v(
            em,
            &format!("vel_ang{k}"),
            &add(&pa, &scale(&kin.s_ang[k], &qd[k])),
        );
        let lin = bind_v(
            em,
            &format!("vel_lin{k}"),
            &add(&pl, &scale(&kin.s_lin[k], &qd[k])),
        );
        m.ang.push(ang);
        m.lin.push(lin);
    }
    m
}

/// `a_k = a_parent + S_k q̈_k + (v_parent × S_k) q̇_k`, with the base accelerating upwards at
/// `gravity` (so gravity need not appear anywhere else).
pub fn accelerations(
    em: &mut Emitter,
    tree: &Tree,
    kin: &Kinematics,
    vel: &Motion,
    qd: &[Sym],
    qdd: Option<&[Sym]>,
    gravity: f64,
) -> Motion {
    let mut m = Motion {
        ang: Vec::new(),
        lin: Vec::new(),
    };
    for (k, body) in tree.bodies.iter().enumerate() {
        let (pa, pl, va, vl) = match body.parent {
            Some(p) => (
                m.ang[p].clone(),
                m.lin[p].clone(),
                vel.ang[p].clone(),
                vel.lin[p].clone(),
            ),
            None => (zero_v(), num_v(&[0.0, 0.0, gravity]), zero_v(), zero_v()),
        };
        // (ω_p, v_p) × (z, o × z), times q̇_k.
        let cross_ang = cross(&va, &kin.s_ang[k]);
        let cross_lin = add(&cross(&va, &kin.s_lin[k]), &cross(&vl, &kin.s_ang[k]));
        let mut ang = add(&pa, &scale(&cross_ang, &qd[k]));
        let mut lin = add(&pl, &scale(&cross_lin, &qd[k]));
        if let Some(qdd) = qdd {
            ang = add(&ang, &scale(&kin.s_ang[k], &qdd[k]));
            lin = add(&lin, &scale(&kin.s_lin[k], &qdd[k]));
        }
        m.ang.push(bind_v(em, &format!("acc_ang{k}"), &ang));
        m.lin.push(bind_v(em, &format!("acc_lin{k}"), &lin));
    }
    m
}

/// A spatial inertia about the world origin: mass, first moment `h = m c`, and the
/// rotational inertia about the origin (xx, yy, zz, xy, xz, yz).
#[derive(Clone)]
pub struct SpatialInertia {
    /// Mass.
    pub mass: Sym,
    /// First moment of mass.
    pub h: V3,
    /// Rotational inertia about the world origin (symmetric; 6 entries).
    pub rot: [Sym; 6],
}

const SYM_INDEX: [(usize, usize); 6] = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)];

impl SpatialInertia {
    fn entry(&self, r: usize, c: usize) -> Sym {
        let k = SYM_INDEX
            .iter()
            .position(|&(a, b)| (a, b) == (r, c) || (a, b) == (c, r))
            .unwrap_or(0);
        self.rot[k].clone()
    }

    /// `I (ω, v) = (Ī ω + h × v, m v − h × ω)`.
    pub fn apply(&self, ang: &V3, lin: &V3) -> (V3, V3) {
        let mut moment = cross(&self.h, lin);
        for (r, out) in moment.iter_mut().enumerate() {
            let row = [self.entry(r, 0), self.entry(r, 1), self.entry(r, 2)];
            *out = &dot(&row, ang) + out;
        }
        let force = sub(&scale(lin, &self.mass), &cross(&self.h, ang));
        (moment, force)
    }

    fn add(&self, other: &SpatialInertia) -> SpatialInertia {
        let mut rot = self.rot.clone();
        for (out, o) in rot.iter_mut().zip(&other.rot) {
            *out = &*out + o;
        }
        SpatialInertia {
            mass: &self.mass + &other.mass,
            h: add(&self.h, &other.h),
            rot,
        }
    }

    fn bind(&self, em: &mut Emitter, name: &str) -> SpatialInertia {
        let names = ["xx", "yy", "zz", "xy", "xz", "yz"];
        let mut rot = self.rot.clone();
        for (out, n) in rot.iter_mut().zip(names) {
            *out = em.bind(&format!("{name}_i{n}"), out);
        }
        SpatialInertia {
            mass: em.bind(&format!("{name}_m"), &self.mass),
            h: bind_v(em, &format!("{name}_h"), &self.h),
            rot,
        }
    }
}

/// Each body's spatial inertia in the world.
pub fn inertias(em: &mut Emitter, tree: &Tree, kin: &Kinematics) -> Vec<SpatialInertia> {
    let mut out = Vec::new();
    for (k, body) in tree.bodies.iter().enumerate() {
        let r = &kin.rot[k];
        let com = bind_v(
            em,
            &format!("com{k}"),
            &add(&kin.pos[k], &mat_vec(r, &num_v(&body.com))),
        );
        let mass = Sym::num(body.mass);
        let h = bind_v(em, &format!("h{k}"), &scale(&com, &mass));
        // R I Rᵀ, then the parallel-axis shift m(|c|² 1 − c cᵀ) = (h·c) 1 − h cᵀ.
        let ri = mat_mat(r, &num_m(&body.inertia));
        let ri = bind_m(em, &format!("ri{k}"), &ri);
        let hc = em.bind(&format!("hc{k}"), &dot(&h, &com));
        let rot = SYM_INDEX.map(|(a, b)| {
            let row_b = [r[b][0].clone(), r[b][1].clone(), r[b][2].clone()];
            let rotated = dot(&ri[a], &row_b);
            let shift = if a == b {
                &hc - &(&h[a] * &com[b])
            } else {
                -&(&h[a] * &com[b])
            };
            &rotated + &shift
        });
        let inertia = SpatialInertia { mass, h, rot };
        out.push(inertia.bind(em, &format!("in{k}")));
    }
    out
}

/// `S_jᵀ F`.
fn project(kin: &Kinematics, j: usize, moment: &V3, force: &V3) -> Sym {
    &dot(&kin.s_ang[j], moment) + &dot(&kin.s_lin[j], force)
}

/// Composite-rigid-body algorithm: the mass matrix, row-major `n × n`.
pub fn crba(
    em: &mut Emitter,
    tree: &Tree,
    kin: &Kinematics,
    inertia: &[SpatialInertia],
) -> Vec<Vec<Sym>> {
    let n = tree.bodies.len();
    let mut composite: Vec<SpatialInertia> = inertia.to_vec();
    let mut mass = vec![vec![Sym::num(0.0); n]; n];
    for k in (0..n).rev() {
        let ic = composite[k].bind(em, &format!("ic{k}"));
        if let Some(p) = tree.bodies[k].parent {
            composite[p] = composite[p].add(&ic);
        }
        let (fm, ff) = ic.apply(&kin.s_ang[k], &kin.s_lin[k]);
        let fm = bind_v(em, &format!("fm{k}"), &fm);
        let ff = bind_v(em, &format!("ff{k}"), &ff);
        let mut cursor = Some(k);
        while let Some(j) = cursor {
            let entry = em.bind(&format!("m{j}_{k}"), &project(kin, j, &fm, &ff));
            mass[j][k] = entry.clone();
            mass[k][j] = entry;
            cursor = tree.bodies[j].parent;
        }
    }
    mass
}

/// Position of a body point in the world.
pub fn point_position(em: &mut Emitter, kin: &Kinematics, p: &BodyPoint, name: &str) -> V3 {
    match p.body {
        Some(b) => bind_v(
            em,
            name,
            &add(&kin.pos[b], &mat_vec(&kin.rot[b], &num_v(&p.xyz))),
        ),
        None => num_v(&p.xyz),
    }
}

/// Columns of the point Jacobian: `z_j × (p − o_j)` for the revolute joints that move the
/// point, `z_j` for the prismatic ones.
pub fn point_jacobian(
    em: &mut Emitter,
    tree: &Tree,
    kin: &Kinematics,
    body: Option<usize>,
    p: &V3,
    name: &str,
) -> Vec<V3> {
    (0..tree.bodies.len())
        .map(|j| {
            if !tree.moves(j, body) {
                zero_v()
            } else if tree.bodies[j].kind == JointKind::Prismatic {
                kin.s_lin[j].clone()
            } else {
                let arm = sub(p, &kin.pos[j]);
                bind_v(em, &format!("{name}_col{j}"), &cross(&kin.s_ang[j], &arm))
            }
        })
        .collect()
}

/// Velocity of a body point: `v_O + ω × p`.
pub fn point_velocity(
    em: &mut Emitter,
    vel: &Motion,
    body: Option<usize>,
    p: &V3,
    name: &str,
) -> V3 {
    match body {
        Some(b) => bind_v(em, name, &add(&vel.lin[b], &cross(&vel.ang[b], p))),
        None => zero_v(),
    }
}

/// Classical acceleration of a body point from spatial ones: `a_O + α × p + ω × ṗ`.
pub fn point_acceleration(
    em: &mut Emitter,
    vel: &Motion,
    acc: &Motion,
    body: Option<usize>,
    p: &V3,
    pv: &V3,
    name: &str,
) -> V3 {
    match body {
        Some(b) => bind_v(
            em,
            name,
            &add(
                &add(&acc.lin[b], &cross(&acc.ang[b], p)),
                &cross(&vel.ang[b], pv),
            ),
        ),
        None => zero_v(),
    }
}

/// Name of a coordinate.
pub fn axis_name(k: usize) -> &'static str {
    AXES[k]
}

/// Recursive Newton–Euler in body coordinates (Featherstone): each body's velocity,
/// acceleration and force live in its own frame, where the inertia and the joint axis are
/// constants, so only the joint rotations depend on `q`. About half the operations of the
/// world-frame form; used for `b` and the inverse dynamics. `qdd = None` means `q̈ = 0`.
pub fn rnea_local(
    em: &mut Emitter,
    tree: &Tree,
    joints: &Joints,
    qd: &[Sym],
    qdd: Option<&[Sym]>,
    gravity: f64,
) -> Vec<Sym> {
    let n = tree.bodies.len();
    // Parent-from-child rotation of each joint and the body origin in the parent frame.
    let mut rot: Vec<M3> = Vec::with_capacity(n);
    let mut offset: Vec<V3> = Vec::with_capacity(n);
    let mut w: Vec<V3> = Vec::with_capacity(n);
    let mut v: Vec<V3> = Vec::with_capacity(n);
    let mut aw: Vec<V3> = Vec::with_capacity(n);
    let mut av: Vec<V3> = Vec::with_capacity(n);
    let mut moment: Vec<V3> = Vec::with_capacity(n);
    let mut force: Vec<V3> = Vec::with_capacity(n);
    for (k, body) in tree.bodies.iter().enumerate() {
        let prismatic = body.kind == JointKind::Prismatic;
        let (r, p) = if prismatic {
            // The rotation is constant; the origin slides along R₀ axis by q.
            let slide = crate::geom::mat_vec(&body.origin_rot, &body.axis);
            let p = add(
                &num_v(&body.origin_pos),
                &scale(&num_v(&slide), &joints.q[k]),
            );
            (num_m(&body.origin_rot), bind_v(em, &format!("p{k}"), &p))
        } else {
            let rj = joint_rotation(em, body.axis_kind(), &joints.cos[k], &joints.sin[k], k);
            let r = bind_m(
                em,
                &format!("x{k}"),
                &mat_mat(&num_m(&body.origin_rot), &rj),
            );
            (r, num_v(&body.origin_pos))
        };
        let axis = num_v(&body.axis);
        let (pw, pv, paw, pav) = match body.parent {
            Some(j) => (w[j].clone(), v[j].clone(), aw[j].clone(), av[j].clone()),
            None => (zero_v(), zero_v(), zero_v(), num_v(&[0.0, 0.0, gravity])),
        };
        // Motion transform parent → child: (Rᵀ ω, Rᵀ (v + ω × p)), plus S q̇ with
        // S = (axis, 0) (revolute) or (0, axis) (prismatic).
        let sq = scale(&axis, &qd[k]);
        let mut wk = mat_t_vec(&r, &pw);
        let mut vk = mat_t_vec(&r, &add(&pv, &cross(&pw, &p)));
        if prismatic {
            vk = add(&vk, &sq);
        } else {
            wk = add(&wk, &sq);
        }
        let wk = bind_v(em, &format!("w{k}"), &wk);
        let vk = bind_v(em, &format!("v{k}"), &vk);
        let mut awk = mat_t_vec(&r, &paw);
        let mut avk = mat_t_vec(&r, &add(&pav, &cross(&paw, &p)));
        // + v × (S q̇): (ω × axis q̇, v × axis q̇) for revolute, (0, ω × axis q̇) for
        // prismatic; + S q̈.
        if prismatic {
            avk = add(&avk, &cross(&wk, &sq));
            if let Some(qdd) = qdd {
                avk = add(&avk, &scale(&axis, &qdd[k]));
            }
        } else {
            awk = add(&awk, &cross(&wk, &sq));
            avk = add(&avk, &cross(&vk, &sq));
            if let Some(qdd) = qdd {
                awk = add(&awk, &scale(&axis, &qdd[k]));
            }
        }
        let awk = bind_v(em, &format!("aw{k}"), &awk);
        let avk = bind_v(em, &format!("av{k}"), &avk);
        // Constant spatial inertia at the body origin.
        let c = body.com;
        let m = body.mass;
        let h = num_v(&crate::geom::scale(&c, m));
        let cc = crate::geom::dot(&c, &c);
        let mut ibar = [[0.0; 3]; 3];
        for (r_, row) in ibar.iter_mut().enumerate() {
            for (c_, e) in row.iter_mut().enumerate() {
                let delta = if r_ == c_ { cc } else { 0.0 };
                *e = body.inertia[r_][c_] + m * (delta - c[r_] * c[c_]);
            }
        }
        let ibar = num_m(&ibar);
        let mass = Sym::num(m);
        let apply = |ang: &V3, lin: &V3| {
            (
                add(&mat_vec(&ibar, ang), &cross(&h, lin)),
                sub(&scale(lin, &mass), &cross(&h, ang)),
            )
        };
        let (ia_n, ia_f) = apply(&awk, &avk);
        let (iv_n, iv_f) = apply(&wk, &vk);
        let iv_n = bind_v(em, &format!("lw{k}"), &iv_n);
        let iv_f = bind_v(em, &format!("pv{k}"), &iv_f);
        moment.push(add(&ia_n, &add(&cross(&wk, &iv_n), &cross(&vk, &iv_f))));
        force.push(add(&ia_f, &cross(&wk, &iv_f)));
        rot.push(r);
        offset.push(p);
        w.push(wk);
        v.push(vk);
        aw.push(awk);
        av.push(avk);
    }
    let mut tau = vec![Sym::num(0.0); n];
    for k in (0..n).rev() {
        let nk = bind_v(em, &format!("n{k}"), &moment[k]);
        let fk = bind_v(em, &format!("f{k}"), &force[k]);
        // τ = Sᵀ f: the moment about the axis, or the force along it.
        let along = match tree.bodies[k].kind {
            JointKind::Revolute => &nk,
            JointKind::Prismatic => &fk,
        };
        tau[k] = em.bind(
            &format!("tau{k}"),
            &dot(&num_v(&tree.bodies[k].axis), along),
        );
        if let Some(j) = tree.bodies[k].parent {
            // Force transform child → parent: (R n + p × R f, R f).
            let rf = bind_v(em, &format!("rf{k}"), &mat_vec(&rot[k], &fk));
            let rn = mat_vec(&rot[k], &nk);
            moment[j] = add(&moment[j], &add(&rn, &cross(&offset[k], &rf)));
            force[j] = add(&force[j], &rf);
        }
    }
    tau
}

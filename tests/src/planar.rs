//! Hand-written planar test robots with closed-form dynamics (uniform rods, x–z plane,
//! gravity along −z), used to test the constrained dynamics, WBC and plant independently of the
//! generated Scorpio code.
//!
//! `Planar<NQ, NA, NC>` is a serial chain of `NQ` revolute joints about the base y axis
//! (absolute link angle `θ_i = q_0 + … + q_i`, measured from +x towards +z). The first `NA`
//! joints are actuated. With `NC = 2` the chain's tip is pinned (x and z) to a ground point,
//! closing one loop (a four-bar for `NQ = 3`); with `NC = 0` it is a free arm. Task frame `k`
//! is the far end of link `k`.
//!
//! `M = Σ m_i J_ciᵀ J_ci + I_i J_ωiᵀ J_ωi`, `b = Σ m_i J_ciᵀ (J̇_ci q̇) + ∂V/∂q`: exact for planar
//! rigid bodies (no gyroscopic term in the plane).

#![allow(clippy::needless_range_loop)] // closed-form sums over joints, indexed as in the formulas

use hmpc_core::model::{FrameKinematics, ModelError, RobotModel};
use hmpc_core::scalar::Scalar;
use nalgebra::{SMatrix, SVector, Vector3};

const G: f64 = 9.81;
const NAMES: [&str; 8] = ["j0", "j1", "j2", "j3", "j4", "j5", "j6", "j7"];
const FRAMES: [&str; 8] = [
    "end0", "end1", "end2", "end3", "end4", "end5", "end6", "end7",
];

const fn first<const N: usize>() -> [usize; N] {
    let mut a = [0; N];
    let mut i = 0;
    while i < N {
        a[i] = i;
        i += 1;
    }
    a
}

const fn names<const N: usize>() -> [&'static str; N] {
    let mut a = [""; N];
    let mut i = 0;
    while i < N {
        a[i] = NAMES[i];
        i += 1;
    }
    a
}

/// A planar serial chain, optionally closed at its tip.
#[derive(Clone, Debug)]
pub struct Planar<const NQ: usize, const NA: usize, const NC: usize> {
    /// Link lengths, metres.
    pub lengths: [f64; NQ],
    /// Link masses, kg (uniform rods).
    pub masses: [f64; NQ],
    /// Ground point the tip is pinned to when `NC = 2` (x, z).
    pub anchor: [f64; 2],
}

/// Per-link angles and the positions/derivatives needed by every query.
struct Chain<S: Scalar, const NQ: usize> {
    cos: [S; NQ],
    sin: [S; NQ],
    omega: [S; NQ],
}

impl<const NQ: usize, const NA: usize, const NC: usize> Planar<NQ, NA, NC> {
    fn chain<S: Scalar>(&self, q: &SVector<S, NQ>, qd: &SVector<S, NQ>) -> Chain<S, NQ> {
        let mut c = Chain {
            cos: [S::zero(); NQ],
            sin: [S::zero(); NQ],
            omega: [S::zero(); NQ],
        };
        let mut theta = S::zero();
        let mut omega = S::zero();
        for i in 0..NQ {
            theta += q[i];
            omega += qd[i];
            c.cos[i] = theta.cos();
            c.sin[i] = theta.sin();
            c.omega[i] = omega;
        }
        c
    }

    /// Kinematics of the point at fraction `frac` along link `link` (1 = its far end):
    /// position (x, z), Jacobian rows (x, z), and J̇q̇ (x, z).
    fn point<S: Scalar>(
        &self,
        c: &Chain<S, NQ>,
        link: usize,
        frac: f64,
    ) -> ([S; 2], [[S; NQ]; 2], [S; 2]) {
        let mut p = [S::zero(); 2];
        let mut jac = [[S::zero(); NQ]; 2];
        let mut acc = [S::zero(); 2];
        for i in 0..=link {
            let len = S::from_f64(if i == link {
                self.lengths[i] * frac
            } else {
                self.lengths[i]
            });
            p[0] += len * c.cos[i];
            p[1] += len * c.sin[i];
            for j in 0..=i {
                jac[0][j] -= len * c.sin[i];
                jac[1][j] += len * c.cos[i];
            }
            let w2 = c.omega[i] * c.omega[i];
            acc[0] -= len * c.cos[i] * w2;
            acc[1] -= len * c.sin[i] * w2;
        }
        (p, jac, acc)
    }

    /// Potential energy `Σ m_i g z_ci`, joules.
    pub fn potential<S: Scalar>(&self, q: &SVector<S, NQ>) -> S {
        let c = self.chain(q, &SVector::from_element(S::zero()));
        let mut v = S::zero();
        for i in 0..NQ {
            let (p, _, _) = self.point(&c, i, 0.5);
            v += S::from_f64(self.masses[i] * G) * p[1];
        }
        v
    }
}

impl<const NQ: usize, const NA: usize, const NC: usize> RobotModel<NQ, NA, NC>
    for Planar<NQ, NA, NC>
{
    const NAME: &'static str = "planar-test";
    const JOINT_NAMES: [&'static str; NQ] = names::<NQ>();
    const ACTUATED: [usize; NA] = first::<NA>();
    const TASK_FRAMES: &'static [&'static str] = &FRAMES;

    fn mass_matrix<S: Scalar>(&self, q: &SVector<S, NQ>, mass: &mut SMatrix<S, NQ, NQ>) {
        let c = self.chain(q, &SVector::from_element(S::zero()));
        mass.fill(S::zero());
        for i in 0..NQ {
            let (_, jac, _) = self.point(&c, i, 0.5);
            let m = S::from_f64(self.masses[i]);
            let inertia = S::from_f64(self.masses[i] * self.lengths[i] * self.lengths[i] / 12.0);
            for a in 0..NQ {
                for b in 0..NQ {
                    let mut v = m * (jac[0][a] * jac[0][b] + jac[1][a] * jac[1][b]);
                    if a <= i && b <= i {
                        v += inertia;
                    }
                    mass[(a, b)] += v;
                }
            }
        }
    }

    fn bias<S: Scalar>(&self, q: &SVector<S, NQ>, qd: &SVector<S, NQ>, bias: &mut SVector<S, NQ>) {
        let c = self.chain(q, qd);
        bias.fill(S::zero());
        for i in 0..NQ {
            let (_, jac, acc) = self.point(&c, i, 0.5);
            let m = S::from_f64(self.masses[i]);
            for a in 0..NQ {
                bias[a] += m * (jac[0][a] * acc[0] + jac[1][a] * acc[1])
                    + S::from_f64(self.masses[i] * G) * jac[1][a];
            }
        }
    }

    fn inverse_dynamics<S: Scalar>(
        &self,
        q: &SVector<S, NQ>,
        qd: &SVector<S, NQ>,
        qdd: &SVector<S, NQ>,
        tau: &mut SVector<S, NQ>,
    ) {
        let mut mass = SMatrix::from_element(S::zero());
        self.mass_matrix(q, &mut mass);
        self.bias(q, qd, tau);
        for a in 0..NQ {
            for b in 0..NQ {
                tau[a] += mass[(a, b)] * qdd[b];
            }
        }
    }

    fn potential_energy<S: Scalar>(&self, q: &SVector<S, NQ>) -> S {
        self.potential(q)
    }

    fn loop_residual<S: Scalar>(&self, q: &SVector<S, NQ>, residual: &mut SVector<S, NC>) {
        let c = self.chain(q, &SVector::from_element(S::zero()));
        let (p, _, _) = self.point(&c, NQ - 1, 1.0);
        for r in 0..NC {
            residual[r] = p[r] - S::from_f64(self.anchor[r]);
        }
    }

    fn constraint_jacobian<S: Scalar>(
        &self,
        q: &SVector<S, NQ>,
        jacobian: &mut SMatrix<S, NC, NQ>,
    ) {
        let c = self.chain(q, &SVector::from_element(S::zero()));
        let (_, jac, _) = self.point(&c, NQ - 1, 1.0);
        for r in 0..NC {
            for j in 0..NQ {
                jacobian[(r, j)] = jac[r][j];
            }
        }
    }

    fn constraint_bias<S: Scalar>(
        &self,
        q: &SVector<S, NQ>,
        qd: &SVector<S, NQ>,
        bias: &mut SVector<S, NC>,
    ) {
        let c = self.chain(q, qd);
        let (_, _, acc) = self.point(&c, NQ - 1, 1.0);
        for r in 0..NC {
            bias[r] = acc[r];
        }
    }

    fn frame_position<S: Scalar>(
        &self,
        frame: usize,
        q: &SVector<S, NQ>,
    ) -> Result<Vector3<S>, ModelError> {
        let mut out = FrameKinematics::zeros();
        self.frame_kinematics(frame, q, &SVector::from_element(S::zero()), &mut out)?;
        Ok(out.position)
    }

    fn frame_kinematics<S: Scalar>(
        &self,
        frame: usize,
        q: &SVector<S, NQ>,
        qd: &SVector<S, NQ>,
        out: &mut FrameKinematics<S, NQ>,
    ) -> Result<(), ModelError> {
        if frame >= NQ {
            return Err(ModelError::UnknownFrame);
        }
        let c = self.chain(q, qd);
        let (p, jac, acc) = self.point(&c, frame, 1.0);
        out.position = Vector3::new(p[0], S::zero(), p[1]);
        out.bias = Vector3::new(acc[0], S::zero(), acc[1]);
        out.jacobian.fill(S::zero());
        for j in 0..NQ {
            out.jacobian[(0, j)] = jac[0][j];
            out.jacobian[(2, j)] = jac[1][j];
        }
        Ok(())
    }
}

/// A free, fully actuated 3-link arm (no loop).
pub type FreeArm3 = Planar<3, 3, 0>;
/// A four-bar linkage: 3 moving links, crank actuated, tip pinned to the ground.
pub type FourBar = Planar<3, 1, 2>;
/// A closed 6-bar chain (5 moving links, tip pinned): 3 DOF, joints 0–2 actuated, 3–4 passive.
pub type SixBar = Planar<5, 3, 2>;

/// The free arm used in the tests.
pub fn free_arm() -> FreeArm3 {
    Planar {
        lengths: [0.4, 0.35, 0.25],
        masses: [3.0, 2.0, 1.0],
        anchor: [0.0, 0.0],
    }
}

/// A four-bar: ground link 0.5 m (anchor at x = 0.5), crank 0.2, coupler 0.55, rocker 0.4.
pub fn four_bar() -> FourBar {
    Planar {
        lengths: [0.2, 0.55, 0.4],
        masses: [1.0, 2.0, 1.5],
        anchor: [0.5, 0.0],
    }
}

/// The loop-closed configuration of [`four_bar`] at crank angle `crank` (elbow-up branch),
/// by intersecting the coupler and rocker circles.
pub fn four_bar_closed(crank: f64) -> SVector<f64, 3> {
    let m = four_bar();
    let [l1, l2, l3] = m.lengths;
    let b = [l1 * crank.cos(), l1 * crank.sin()];
    let d = m.anchor;
    let (dx, dz) = (d[0] - b[0], d[1] - b[1]);
    let dist = (dx * dx + dz * dz).sqrt();
    let along = (l2 * l2 - l3 * l3 + dist * dist) / (2.0 * dist);
    let across = (l2 * l2 - along * along).sqrt();
    let c = [
        b[0] + along * dx / dist - across * dz / dist,
        b[1] + along * dz / dist + across * dx / dist,
    ];
    let t1 = crank;
    let t2 = (c[1] - b[1]).atan2(c[0] - b[0]);
    let t3 = (d[1] - c[1]).atan2(d[0] - c[0]);
    let q = SVector::from([t1, t2 - t1, t3 - t2]);
    close_loop(&m, q, 1)
}

/// A six-bar: five links, tip pinned at x = 0.6.
pub fn six_bar() -> SixBar {
    Planar {
        lengths: [0.3, 0.3, 0.25, 0.3, 0.35],
        masses: [2.0, 1.5, 1.2, 1.0, 1.3],
        anchor: [0.6, 0.0],
    }
}

/// A loop-closed configuration of [`six_bar`] near `guess` (Newton on the two passive joints
/// and the third actuated one, keeping the first `fixed` joints).
pub fn six_bar_closed(guess: [f64; 5]) -> SVector<f64, 5> {
    close_loop(&six_bar(), SVector::from(guess), 3)
}

/// Closes the loop of `model` by Newton steps on the joints from `fixed` on (least-norm).
pub fn close_loop<const NQ: usize, const NA: usize, const NC: usize>(
    model: &Planar<NQ, NA, NC>,
    mut q: SVector<f64, NQ>,
    fixed: usize,
) -> SVector<f64, NQ> {
    for _ in 0..50 {
        let mut r = SVector::<f64, NC>::zeros();
        model.loop_residual(&q, &mut r);
        if r.norm() < 1e-14 {
            break;
        }
        let mut jac = SMatrix::<f64, NC, NQ>::zeros();
        model.constraint_jacobian(&q, &mut jac);
        for j in 0..fixed.min(NQ) {
            jac.column_mut(j).fill(0.0);
        }
        let jjt = jac * jac.transpose();
        let step = jac.transpose() * jjt.try_inverse().expect("closure Jacobian singular") * r;
        q -= step;
    }
    let mut r = SVector::<f64, NC>::zeros();
    model.loop_residual(&q, &mut r);
    assert!(r.norm() < 1e-10, "loop did not close: residual {r}");
    q
}

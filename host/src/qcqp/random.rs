//! Random feasible, strictly convex QCQPs for tests and benchmarks (deterministic from a seed).
#![allow(clippy::needless_range_loop)]

use super::{QcqpProblem, QuadConstraint};

/// A small deterministic generator (SplitMix64), so tests and benches need no RNG crate.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `[0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// Shape of a random problem.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shape {
    /// Variables.
    pub n: usize,
    /// Equalities.
    pub n_eq: usize,
    /// General inequality rows.
    pub n_ineq: usize,
    /// Bound both sides of every variable (else no bounds).
    pub bounds: bool,
    /// Quadratic constraints.
    pub n_quad: usize,
    /// Rank of each quadratic constraint.
    pub rank: usize,
}

impl Shape {
    /// The MPC's condensed shape: 80 variables, 40 equalities, 160 bound rows,
    /// 10 rank-2 quadratic constraints.
    pub const MPC: Shape = Shape {
        n: 80,
        n_eq: 40,
        n_ineq: 0,
        bounds: true,
        n_quad: 10,
        rank: 2,
    };
}

/// A random feasible, strictly convex QCQP. A random point `x0` is strictly feasible; the cost
/// pulls away from it so that some bounds and quadratic constraints are active at the optimum.
pub fn feasible(shape: Shape, rng: &mut Rng) -> QcqpProblem {
    let n = shape.n;
    let mut pr = QcqpProblem::new(n);
    // P = MᵀM/k + I, strictly convex.
    let k = n.max(2) / 2;
    let m: Vec<f64> = (0..k * n).map(|_| rng.normal()).collect();
    for i in 0..n {
        for j in 0..n {
            let v: f64 = (0..k).map(|r| m[r * n + i] * m[r * n + j]).sum();
            pr.p[i * n + j] = v / k as f64 + if i == j { 1.0 } else { 0.0 };
        }
    }
    let x0: Vec<f64> = (0..n).map(|_| rng.range(-0.5, 0.5)).collect();
    pr.q = (0..n).map(|_| 3.0 * rng.normal()).collect();
    for _ in 0..shape.n_eq {
        let row: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
        pr.b.push(row.iter().zip(&x0).map(|(a, x)| a * x).sum());
        pr.a.extend(row);
    }
    for _ in 0..shape.n_ineq {
        let row: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
        let gx: f64 = row.iter().zip(&x0).map(|(a, x)| a * x).sum();
        pr.h.push(gx + rng.range(0.0, 1.0));
        pr.g.extend(row);
    }
    if shape.bounds {
        for j in 0..n {
            pr.lower[j] = x0[j] - rng.range(0.05, 1.0);
            pr.upper[j] = x0[j] + rng.range(0.05, 1.0);
        }
    }
    for _ in 0..shape.n_quad {
        let l_cols: Vec<Vec<f64>> = (0..shape.rank)
            .map(|_| (0..n).map(|_| rng.normal() / (n as f64).sqrt()).collect())
            .collect();
        let q: Vec<f64> = (0..n).map(|_| 0.3 * rng.normal()).collect();
        let at_x0: f64 = l_cols
            .iter()
            .map(|l| l.iter().zip(&x0).map(|(a, x)| a * x).sum::<f64>().powi(2))
            .sum::<f64>()
            * 0.5
            + q.iter().zip(&x0).map(|(a, x)| a * x).sum::<f64>();
        let r = -at_x0 - rng.range(0.01, 0.5);
        pr.quadratic.push(QuadConstraint { l_cols, q, r });
    }
    pr
}

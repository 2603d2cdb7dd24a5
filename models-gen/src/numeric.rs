//! The generator's algorithms evaluated on numbers: with every input known, a [`Sym`] folds to
//! a number, so running [`algo`] gives the values the generated code will compute (the same
//! operations, in `f64`). Used to refuse a singular mass matrix before writing any code, and
//! by tests that need a model's numbers without compiling it.

use crate::algo::{self, Joints};
use crate::sym::{Emitter, Sym};
use crate::tree::Tree;

fn joints(q: &[f64]) -> Joints {
    Joints {
        q: q.iter().map(|&v| Sym::num(v)).collect(),
        cos: q.iter().map(|v| Sym::num(v.cos())).collect(),
        sin: q.iter().map(|v| Sym::num(v.sin())).collect(),
    }
}

fn number(s: &Sym) -> f64 {
    // Every input is a number, so every result is one; NaN marks a broken invariant.
    s.as_number().unwrap_or(f64::NAN)
}

/// `M(q)` as rows (CRBA), `q` in tree order.
pub fn mass_matrix(tree: &Tree, q: &[f64]) -> Vec<Vec<f64>> {
    let mut em = Emitter::new();
    let j = joints(q);
    let kin = algo::kinematics(&mut em, tree, &j);
    let inertia = algo::inertias(&mut em, tree, &kin);
    algo::crba(&mut em, tree, &kin, &inertia)
        .iter()
        .map(|row| row.iter().map(number).collect())
        .collect()
}

/// `b(q, q̇)` (RNEA at `q̈ = 0`, gravity `gravity` along −z of the base).
pub fn bias(tree: &Tree, q: &[f64], qd: &[f64], gravity: f64) -> Vec<f64> {
    let mut em = Emitter::new();
    let j = joints(q);
    let qd: Vec<Sym> = qd.iter().map(|&v| Sym::num(v)).collect();
    algo::rnea_local(&mut em, tree, &j, &qd, None, gravity)
        .iter()
        .map(number)
        .collect()
}

/// The first joint at which the Cholesky factorisation of `m` meets a pivot at or below
/// `1e-12` of the largest diagonal entry (the matrix is singular there), with that pivot.
pub fn first_singular_pivot(m: &[Vec<f64>]) -> Option<(usize, f64)> {
    let n = m.len();
    let scale = (0..n).map(|k| m[k][k].abs()).fold(0.0, f64::max);
    let mut l = vec![vec![0.0; n]; n];
    for k in 0..n {
        let pivot = m[k][k] - (0..k).map(|i| l[k][i] * l[k][i]).sum::<f64>();
        // Not `pivot <= …`: a NaN pivot must count as singular too.
        if pivot.partial_cmp(&(1e-12 * scale)) != Some(std::cmp::Ordering::Greater) {
            return Some((k, pivot));
        }
        l[k][k] = pivot.sqrt();
        for r in k + 1..n {
            let dot: f64 = (0..k).map(|i| l[r][i] * l[k][i]).sum();
            l[r][k] = (m[r][k] - dot) / l[k][k];
        }
    }
    None
}

//! The generated `M` and `b` agree with Lagrange's equations evaluated by finite differences:
//! `b(q, q̇) = Ṁ q̇ − ½ ∂(q̇ᵀ M q̇)/∂q + ∂U/∂q`, with `Ṁ` and the gradients by central
//! differences of the generated `mass_matrix` and `potential_energy`. RNEA (for `b`), CRBA
//! (for `M`) and the potential are separate generated code paths, so this is a real check.
//! Also `inverse_dynamics(q, q̇, q̈) = M q̈ + b`. Both Scorpio models and the Panda.

use hmpc_core::model::RobotModel;
use hmpc_core::models::{Panda, Scorpio, ScorpioReduced};
use nalgebra::{SMatrix, SVector};

fn lcg(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

fn mass<M: RobotModel<N, A, C>, const N: usize, const A: usize, const C: usize>(
    m: &M,
    q: &SVector<f64, N>,
) -> SMatrix<f64, N, N> {
    let mut out = SMatrix::zeros();
    m.mass_matrix(q, &mut out);
    out
}

fn check<M: RobotModel<N, A, C>, const N: usize, const A: usize, const C: usize>(
    m: &M,
) -> (f64, f64) {
    let mut seed = 7u64;
    let h = 1e-6;
    let (mut worst_lagrange, mut worst_id) = (0.0f64, 0.0f64);
    for _ in 0..20 {
        let q = SVector::<f64, N>::from_fn(|_, _| 2.0 * lcg(&mut seed));
        let qd = SVector::<f64, N>::from_fn(|_, _| 2.0 * lcg(&mut seed));
        let qdd = SVector::<f64, N>::from_fn(|_, _| 2.0 * lcg(&mut seed));
        let mut expected = SVector::<f64, N>::zeros();
        // Ṁ q̇ by a central difference along q̇.
        let mdot = (mass(m, &(q + qd * h)) - mass(m, &(q - qd * h))) / (2.0 * h);
        expected += mdot * qd;
        for k in 0..N {
            let mut e = SVector::<f64, N>::zeros();
            e[k] = h;
            let kin = |q: &SVector<f64, N>| 0.5 * (qd.transpose() * mass(m, q) * qd)[0];
            expected[k] -= (kin(&(q + e)) - kin(&(q - e))) / (2.0 * h);
            expected[k] +=
                (m.potential_energy(&(q + e)) - m.potential_energy(&(q - e))) / (2.0 * h);
        }
        let mut b = SVector::<f64, N>::zeros();
        m.bias(&q, &qd, &mut b);
        worst_lagrange = worst_lagrange.max((b - expected).amax() / (1.0 + b.amax()));
        let mut tau = SVector::<f64, N>::zeros();
        m.inverse_dynamics(&q, &qd, &qdd, &mut tau);
        worst_id = worst_id.max((tau - (mass(m, &q) * qdd + b)).amax());
    }
    (worst_lagrange, worst_id)
}

#[test]
fn reduced_bias_matches_lagrange_equations() {
    let (lagrange, id) = check(&ScorpioReduced);
    println!("scorpio-reduced: Lagrange rel err {lagrange:.2e}, ID vs M qdd + b {id:.2e}");
    assert!(lagrange < 1e-6 && id < 1e-10);
}

#[test]
fn full_bias_matches_lagrange_equations() {
    let (lagrange, id) = check(&Scorpio);
    println!("scorpio: Lagrange rel err {lagrange:.2e}, ID vs M qdd + b {id:.2e}");
    assert!(lagrange < 1e-6 && id < 1e-10);
}

#[test]
fn panda_bias_matches_lagrange_equations() {
    let (lagrange, id) = check(&Panda);
    println!("panda: Lagrange rel err {lagrange:.2e}, ID vs M qdd + b {id:.2e}");
    assert!(lagrange < 1e-6 && id < 1e-10);
}

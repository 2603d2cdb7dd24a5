//! The generated mass matrix is symmetric positive definite over random configurations
//! (proptest), and `Ṁ − 2C` is skew-symmetric with `C` the Christoffel matrix built from the
//! exact (dual-number) derivatives of the generated `M`; `C q̇` must also equal the velocity part
//! of the generated RNEA bias, which ties the two generated algorithms together.

use hmpc_core::model::RobotModel;
use hmpc_core::models::{Panda, Scorpio, ScorpioReduced};
use hmpc_core::scalar::Dual;
use nalgebra::{DMatrix, SMatrix, SVector};
use proptest::prelude::*;

/// Smallest eigenvalue any sampled configuration may have (kg m²). The lightest direction
/// is a wrist joint of the full model, about 1e-3 kg m².
const MIN_EIGENVALUE: f64 = 1e-5;

fn mass<M: RobotModel<N, A, C>, const N: usize, const A: usize, const C: usize>(
    m: &M,
    q: &[f64],
) -> SMatrix<f64, N, N> {
    let q = SVector::<f64, N>::from_fn(|i, _| q[i]);
    let mut out = SMatrix::zeros();
    m.mass_matrix(&q, &mut out);
    out
}

/// (asymmetry, smallest eigenvalue, condition number).
fn spd_margins<const N: usize>(mass: &SMatrix<f64, N, N>) -> (f64, f64, f64) {
    let asym = (mass - mass.transpose()).amax();
    let eig = DMatrix::from_iterator(N, N, mass.iter().copied())
        .symmetric_eigen()
        .eigenvalues;
    (asym, eig.min(), eig.max() / eig.min())
}

/// Symmetric to round-off, and no eigenvalue under [`MIN_EIGENVALUE`].
fn check_spd<M: RobotModel<N, A, C>, const N: usize, const A: usize, const C: usize>(
    m: &M,
    q: &[f64],
) -> Result<(), TestCaseError> {
    let (asym, min, _) = spd_margins(&mass(m, q));
    prop_assert!(asym < 1e-15, "asymmetry {asym}");
    prop_assert!(min > MIN_EIGENVALUE, "smallest eigenvalue {min}");
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn reduced_mass_matrix_is_spd(q in prop::collection::vec(-3.2f64..3.2, 8)) {
        check_spd(&ScorpioReduced, &q)?;
        // And the f32 code factors it too.
        let q32 = SVector::<f32, 8>::from_fn(|i, _| q[i] as f32);
        let mut m32 = SMatrix::<f32, 8, 8>::zeros();
        ScorpioReduced.mass_matrix(&q32, &mut m32);
        prop_assert!(m32.cholesky().is_some());
    }

    #[test]
    fn panda_mass_matrix_is_spd(q in prop::collection::vec(-3.2f64..3.2, 7)) {
        check_spd(&Panda, &q)?;
    }

    #[test]
    fn full_mass_matrix_is_spd(q in prop::collection::vec(-3.2f64..3.2, 11)) {
        check_spd(&Scorpio, &q)?;
    }
}

#[test]
fn report_spd_margins() {
    let mut seed = 3u64;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) * 6.4 - 3.2
    };
    let (mut min_r, mut cond_r, mut min_f, mut cond_f) = (f64::MAX, 0.0f64, f64::MAX, 0.0f64);
    for _ in 0..2000 {
        let q: Vec<f64> = (0..11).map(|_| next()).collect();
        let (_, min, cond) = spd_margins(&mass(&ScorpioReduced, &q[..8]));
        min_r = min_r.min(min);
        cond_r = cond_r.max(cond);
        let (_, min, cond) = spd_margins(&mass(&Scorpio, &q));
        min_f = min_f.min(min);
        cond_f = cond_f.max(cond);
    }
    println!("SPD over 2000 random q: scorpio-reduced λmin {min_r:.3e}, cond ≤ {cond_r:.3e}; scorpio λmin {min_f:.3e}, cond ≤ {cond_f:.3e}");
    assert!(min_r > MIN_EIGENVALUE && min_f > MIN_EIGENVALUE);
}

/// Returns (|C q̇ − (b(q, q̇) − b(q, 0))|∞, |N + Nᵀ|∞) with N = Ṁ − 2C.
fn skew_check<M: RobotModel<N, A, C>, const N: usize, const A: usize, const C: usize>(
    m: &M,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
) -> (f64, f64) {
    let qdual = SVector::<Dual<f64, N>, N>::from_fn(|i, _| Dual::variable(q[i], i));
    let mut mdual = SMatrix::<Dual<f64, N>, N, N>::from_element(Dual::constant(0.0));
    m.mass_matrix(&qdual, &mut mdual);
    let dm = |i: usize, j: usize, k: usize| mdual[(i, j)].deriv[k];
    let mut mdot = SMatrix::<f64, N, N>::zeros();
    let mut c = SMatrix::<f64, N, N>::zeros();
    for i in 0..N {
        for j in 0..N {
            for k in 0..N {
                mdot[(i, j)] += dm(i, j, k) * qd[k];
                c[(i, j)] += 0.5 * (dm(i, j, k) + dm(i, k, j) - dm(j, k, i)) * qd[k];
            }
        }
    }
    let mut b = SVector::<f64, N>::zeros();
    let mut g = SVector::<f64, N>::zeros();
    m.bias(q, qd, &mut b);
    m.bias(q, &SVector::zeros(), &mut g);
    let n = mdot - c * 2.0;
    ((c * qd - (b - g)).amax(), (n + n.transpose()).amax())
}

#[test]
fn mdot_minus_2c_is_skew_and_c_qd_matches_rnea() {
    let mut seed = 5u64;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) * 4.0 - 2.0
    };
    let (mut coriolis, mut skew) = (0.0f64, 0.0f64);
    for _ in 0..20 {
        let q = SVector::<f64, 8>::from_fn(|_, _| next());
        let qd = SVector::<f64, 8>::from_fn(|_, _| next());
        let (a, s) = skew_check(&ScorpioReduced, &q, &qd);
        coriolis = coriolis.max(a);
        skew = skew.max(s);
        let q = SVector::<f64, 11>::from_fn(|_, _| next());
        let qd = SVector::<f64, 11>::from_fn(|_, _| next());
        let (a, s) = skew_check(&Scorpio, &q, &qd);
        coriolis = coriolis.max(a);
        skew = skew.max(s);
        let q = SVector::<f64, 7>::from_fn(|_, _| next());
        let qd = SVector::<f64, 7>::from_fn(|_, _| next());
        let (a, s) = skew_check(&Panda, &q, &qd);
        coriolis = coriolis.max(a);
        skew = skew.max(s);
    }
    println!("|C q̇ − (b − g)| ≤ {coriolis:.1e} N m, |(Ṁ − 2C) + (Ṁ − 2C)ᵀ| ≤ {skew:.1e}");
    assert!(coriolis < 1e-12 && skew < 1e-13);
}

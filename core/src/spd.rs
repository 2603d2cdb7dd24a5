//! In-place Cholesky factorisation and solves for small symmetric positive (semi)definite
//! matrices held in fixed-size buffers.
//!
//! The algorithms of this crate invert `M`, `J_c M⁻¹ J_cᵀ`, task Gram matrices and similar.
//! A rank-deficient matrix must come back as a status, not as NaN, so the factorisation checks
//! every pivot against a tolerance relative to the largest diagonal entry.

use crate::real::{is_finite, lit, sqrt, Real};
use nalgebra::SMatrix;

/// Why a factorisation failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum FactorError {
    /// Pivot `index` fell below `tolerance × max diagonal`: the matrix is (numerically)
    /// singular or indefinite.
    NotPositiveDefinite {
        /// Row of the failing pivot.
        index: usize,
    },
    /// The matrix held a NaN or an infinity.
    NonFinite,
}

/// Overwrites the lower triangle of `a` with `L` where `a = L Lᵀ`, and zeroes the strict
/// upper triangle. Only the lower triangle of `a` is read.
///
/// A pivot `d_i ≤ relative_tolerance · max_j a_jj` (or any non-finite entry) is an error; `a`
/// is then left partially overwritten.
pub fn cholesky_in_place<T: Real, const N: usize>(
    a: &mut SMatrix<T, N, N>,
    relative_tolerance: T,
) -> Result<(), FactorError> {
    let mut max_diag = lit::<T>(0.0);
    for i in 0..N {
        let d = a[(i, i)];
        if !is_finite(d) {
            return Err(FactorError::NonFinite);
        }
        if d > max_diag {
            max_diag = d;
        }
    }
    // An all-zero matrix has no positive pivot; a 0×0 matrix is trivially fine.
    let threshold = relative_tolerance * max_diag;
    for j in 0..N {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if !is_finite(d) {
            return Err(FactorError::NonFinite);
        }
        if d <= threshold || d <= lit(0.0) {
            return Err(FactorError::NotPositiveDefinite { index: j });
        }
        let l_jj = sqrt(d);
        a[(j, j)] = l_jj;
        for i in (j + 1)..N {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / l_jj;
        }
        for i in 0..j {
            a[(i, j)] = lit(0.0);
        }
    }
    Ok(())
}

/// Solves `L Lᵀ X = B` in place (`B ← X`), with `L` from [`cholesky_in_place`].
pub fn cholesky_solve_in_place<T: Real, const N: usize, const K: usize>(
    l: &SMatrix<T, N, N>,
    b: &mut SMatrix<T, N, K>,
) {
    for c in 0..K {
        // Forward: L y = b.
        for i in 0..N {
            let mut s = b[(i, c)];
            for k in 0..i {
                s -= l[(i, k)] * b[(k, c)];
            }
            b[(i, c)] = s / l[(i, i)];
        }
        // Backward: Lᵀ x = y.
        for i in (0..N).rev() {
            let mut s = b[(i, c)];
            for k in (i + 1)..N {
                s -= l[(k, i)] * b[(k, c)];
            }
            b[(i, c)] = s / l[(i, i)];
        }
    }
}

/// Solves `L Lᵀ X = Bᵀ` for a right-hand side given by rows: `bt` is `K × N`, and on return
/// holds `Xᵀ` (so `bt ← bt · (L Lᵀ)⁻¹`, using symmetry).
pub fn cholesky_solve_rows_in_place<T: Real, const N: usize, const K: usize>(
    l: &SMatrix<T, N, N>,
    bt: &mut SMatrix<T, K, N>,
) {
    for r in 0..K {
        for i in 0..N {
            let mut s = bt[(r, i)];
            for k in 0..i {
                s -= l[(i, k)] * bt[(r, k)];
            }
            bt[(r, i)] = s / l[(i, i)];
        }
        for i in (0..N).rev() {
            let mut s = bt[(r, i)];
            for k in (i + 1)..N {
                s -= l[(k, i)] * bt[(r, k)];
            }
            bt[(r, i)] = s / l[(i, i)];
        }
    }
}

/// Writes `(L Lᵀ)⁻¹` into `inverse`, with `L` from [`cholesky_in_place`].
pub fn cholesky_inverse<T: Real, const N: usize>(
    l: &SMatrix<T, N, N>,
    inverse: &mut SMatrix<T, N, N>,
) {
    inverse.fill_with_identity();
    cholesky_solve_in_place(l, inverse);
}

/// Default relative pivot tolerance for `T`: `1000 ε` (about `2e-13` in `f64`, `1e-4` in `f32`).
pub fn default_tolerance<T: Real>() -> T {
    crate::real::epsilon::<T>() * lit(1000.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Vector3};

    #[test]
    fn factor_and_solve_match_known_inverse() {
        let a = Matrix3::new(4.0, 2.0, 0.4, 2.0, 5.0, 1.0, 0.4, 1.0, 3.0);
        let mut l = a;
        cholesky_in_place(&mut l, 1e-12).unwrap();
        let rebuilt = l * l.transpose();
        assert!((rebuilt - a).norm() < 1e-12);
        let mut x = Vector3::new(1.0, -2.0, 0.5);
        let rhs = x;
        cholesky_solve_in_place(&l, &mut x);
        assert!((a * x - rhs).norm() < 1e-12);
        let mut inv = Matrix3::zeros();
        cholesky_inverse(&l, &mut inv);
        assert!((inv * a - Matrix3::identity()).norm() < 1e-12);
        let mut rows = nalgebra::Matrix2x3::new(1.0, 0.0, 2.0, -1.0, 3.0, 0.5);
        let expect = rows * a.try_inverse().unwrap();
        cholesky_solve_rows_in_place(&l, &mut rows);
        assert!((rows - expect).norm() < 1e-12);
    }

    #[test]
    fn singular_matrix_is_reported_not_nan() {
        let v = Vector3::new(1.0f32, 2.0, 3.0);
        let mut a = v * v.transpose();
        assert_eq!(
            cholesky_in_place(&mut a, default_tolerance::<f32>()),
            Err(FactorError::NotPositiveDefinite { index: 1 })
        );
        let mut nan = Matrix3::<f64>::identity();
        nan[(2, 2)] = f64::NAN;
        assert_eq!(
            cholesky_in_place(&mut nan, 1e-12),
            Err(FactorError::NonFinite)
        );
    }
}

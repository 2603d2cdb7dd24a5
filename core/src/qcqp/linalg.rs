//! Small dense kernels on slices: dot products, axpy, in-place Cholesky and triangular solves.
//!
//! Matrices are row-major. Dot products keep four independent accumulators so the compiler can
//! vectorise them (a single accumulator is a serial dependency chain for floats).

use nalgebra::RealField;

/// `Σ a_i b_i` over the common length.
#[inline]
pub fn dot<T: RealField + Copy>(a: &[T], b: &[T]) -> T {
    let len = a.len().min(b.len());
    let (a, b) = (&a[..len], &b[..len]);
    let mut acc = [T::zero(); 4];
    let chunks_a = a.chunks_exact(4);
    let chunks_b = b.chunks_exact(4);
    let (rest_a, rest_b) = (chunks_a.remainder(), chunks_b.remainder());
    for (x, y) in chunks_a.zip(chunks_b) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
        acc[2] += x[2] * y[2];
        acc[3] += x[3] * y[3];
    }
    let mut sum = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in rest_a.iter().zip(rest_b) {
        sum += *x * *y;
    }
    sum
}

/// `y += alpha x` over the common length.
#[inline]
pub fn axpy<T: RealField + Copy>(alpha: T, x: &[T], y: &mut [T]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * *xi;
    }
}

/// `max_i |v_i|` (0 for an empty slice; NaN entries propagate as NaN).
#[inline]
pub fn norm_inf<T: RealField + Copy>(v: &[T]) -> T {
    let mut best = T::zero();
    for x in v {
        let a = x.abs();
        if a > best || is_nan(a) {
            best = a;
        }
    }
    best
}

/// Whether `x` is NaN (RealField has no `is_nan`).
#[inline]
pub fn is_nan<T: PartialOrd>(x: T) -> bool {
    x.partial_cmp(&x).is_none()
}

/// Copies `src` into `dst` over the common length.
#[inline]
pub fn copy<T: Copy>(src: &[T], dst: &mut [T]) {
    for (d, s) in dst.iter_mut().zip(src) {
        *d = *s;
    }
}

/// Sets every entry to `value`.
#[inline]
pub fn fill<T: Copy>(dst: &mut [T], value: T) {
    for d in dst.iter_mut() {
        *d = value;
    }
}

/// In-place Cholesky `K = L Lᵀ` of an `n × n` matrix whose strict lower triangle is in `lower`
/// (row-major, row stride `n`) and whose diagonal is in `diag`. On return the strict lower triangle
/// of `L` replaces `lower` and `L_ii` replaces `diag`. The upper triangle is never touched.
///
/// A pivot that is not above `threshold · |K_ii|` (it lost all but a `threshold` fraction of its
/// diagonal to cancellation; this includes NaN) is replaced by `replacement · max(|K_ii|, 1)`
/// (dynamic regularisation, relative to the row so that badly scaled rows are left alone);
/// the number of replaced pivots is returned.
pub fn cholesky_in_place<T: RealField + Copy>(
    lower: &mut [T],
    diag: &mut [T],
    n: usize,
    threshold: T,
    replacement: T,
) -> usize {
    let n = n.min(diag.len());
    if lower.len() < n * n {
        return n;
    }
    let mut replaced = 0;
    // Rows in blocks of four: the part left of the block is a forward solve with the rows
    // already factored, done for the four rows at once so each factored row is read once.
    let mut i0 = 0;
    while i0 < n {
        let bs = (n - i0).min(4);
        let (done, rest) = lower.split_at_mut(i0 * n);
        if bs == 4 {
            let (r0, rest) = rest.split_at_mut(n);
            let (r1, rest) = rest.split_at_mut(n);
            let (r2, r3) = rest.split_at_mut(n);
            for j in 0..i0 {
                let l = &done[j * n..j * n + j];
                let (mut a0, mut a1, mut a2, mut a3) = (T::zero(), T::zero(), T::zero(), T::zero());
                for ((((lj, x0), x1), x2), x3) in l
                    .iter()
                    .zip(&r0[..j])
                    .zip(&r1[..j])
                    .zip(&r2[..j])
                    .zip(&r3[..j])
                {
                    a0 += *lj * *x0;
                    a1 += *lj * *x1;
                    a2 += *lj * *x2;
                    a3 += *lj * *x3;
                }
                let inv = T::one() / diag[j];
                r0[j] = (r0[j] - a0) * inv;
                r1[j] = (r1[j] - a1) * inv;
                r2[j] = (r2[j] - a2) * inv;
                r3[j] = (r3[j] - a3) * inv;
            }
        } else {
            for r in 0..bs {
                let row = &mut rest[r * n..r * n + i0];
                for j in 0..i0 {
                    let value = row[j] - dot(&row[..j], &done[j * n..j * n + j]);
                    row[j] = value / diag[j];
                }
            }
        }
        // The block's own triangle, row by row.
        for i in i0..i0 + bs {
            let (done, rest) = lower.split_at_mut(i * n);
            let row_i = &mut rest[..i];
            for j in i0..i {
                let value = row_i[j] - dot(&row_i[..j], &done[j * n..j * n + j]);
                row_i[j] = value / diag[j];
            }
            let original = diag[i].abs();
            let mut pivot = diag[i] - dot(row_i, row_i);
            if !(pivot > threshold * original) {
                pivot = replacement * original.max(T::one());
                replaced += 1;
            }
            diag[i] = pivot.sqrt();
        }
        i0 += bs;
    }
    replaced
}

/// Solves `L V = B` in place for `B` stored transposed: `vt` is `n × k` row-major (row `i`
/// holds entry `i` of all `k` right-hand sides), so every update is an axpy over the `k`
/// contiguous columns (four rows of `L` at a time).
pub fn forward_solve_transposed<T: RealField + Copy>(
    lower: &[T],
    diag: &[T],
    n: usize,
    k: usize,
    vt: &mut [T],
) {
    for i in 0..n.min(diag.len()) {
        let (done, rest) = vt.split_at_mut(i * k);
        let target = &mut rest[..k];
        let l = &lower[i * n..i * n + i];
        let mut j = 0;
        while j + 4 <= i {
            let (c0, c1, c2, c3) = (l[j], l[j + 1], l[j + 2], l[j + 3]);
            let (x0, x1) = (&done[j * k..(j + 1) * k], &done[(j + 1) * k..(j + 2) * k]);
            let (x2, x3) = (
                &done[(j + 2) * k..(j + 3) * k],
                &done[(j + 3) * k..(j + 4) * k],
            );
            for ((((t, a), b), c), d) in target.iter_mut().zip(x0).zip(x1).zip(x2).zip(x3) {
                *t -= c0 * *a + c1 * *b + c2 * *c + c3 * *d;
            }
            j += 4;
        }
        while j < i {
            axpy(-l[j], &done[j * k..(j + 1) * k], target);
            j += 1;
        }
        let inv = T::one() / diag[i];
        for t in target.iter_mut() {
            *t *= inv;
        }
    }
}

/// Solves `L y = v` in place (`L` as left by [`cholesky_in_place`]).
pub fn forward_solve<T: RealField + Copy>(lower: &[T], diag: &[T], n: usize, v: &mut [T]) {
    for i in 0..n.min(v.len()).min(diag.len()) {
        let row = &lower[i * n..i * n + i];
        let value = v[i] - dot(row, &v[..i]);
        v[i] = value / diag[i];
    }
}

/// Solves `Lᵀ y = v` in place (`L` as left by [`cholesky_in_place`]).
pub fn backward_solve<T: RealField + Copy>(lower: &[T], diag: &[T], n: usize, v: &mut [T]) {
    for i in (0..n.min(v.len()).min(diag.len())).rev() {
        let value = v[i] / diag[i];
        v[i] = value;
        let row = &lower[i * n..i * n + i];
        axpy(-value, row, &mut v[..i]);
    }
}

/// `y = S x` for a symmetric `n × n` row-major matrix of which only the diagonal and the upper
/// triangle are read.
pub fn symv_upper<T: RealField + Copy>(s: &[T], n: usize, x: &[T], y: &mut [T]) {
    let n = n.min(x.len()).min(y.len());
    if s.len() < n * n {
        return;
    }
    fill(&mut y[..n], T::zero());
    // Four rows at a time: row i of the upper triangle contributes to y_i (dot) and, by
    // symmetry, to y_j for j > i (axpy); the four rows share one pass over x and y.
    let mut i = 0;
    while i + 4 <= n {
        let (r0, r1) = (&s[i * n..(i + 1) * n], &s[(i + 1) * n..(i + 2) * n]);
        let (r2, r3) = (&s[(i + 2) * n..(i + 3) * n], &s[(i + 3) * n..(i + 4) * n]);
        let (x0, x1, x2, x3) = (x[i], x[i + 1], x[i + 2], x[i + 3]);
        // The 4 × 4 diagonal block from its upper triangle.
        let (s01, s02, s03) = (r0[i + 1], r0[i + 2], r0[i + 3]);
        let (s12, s13, s23) = (r1[i + 2], r1[i + 3], r2[i + 3]);
        let (mut a0, mut a1, mut a2, mut a3) = (
            r0[i] * x0 + s01 * x1 + s02 * x2 + s03 * x3,
            s01 * x0 + r1[i + 1] * x1 + s12 * x2 + s13 * x3,
            s02 * x0 + s12 * x1 + r2[i + 2] * x2 + s23 * x3,
            s03 * x0 + s13 * x1 + s23 * x2 + r3[i + 3] * x3,
        );
        let rest = i + 4..n;
        for (((((yj, xj), p0), p1), p2), p3) in y[rest.clone()]
            .iter_mut()
            .zip(&x[rest.clone()])
            .zip(&r0[rest.clone()])
            .zip(&r1[rest.clone()])
            .zip(&r2[rest.clone()])
            .zip(&r3[rest])
        {
            a0 += *p0 * *xj;
            a1 += *p1 * *xj;
            a2 += *p2 * *xj;
            a3 += *p3 * *xj;
            *yj += x0 * *p0 + x1 * *p1 + x2 * *p2 + x3 * *p3;
        }
        y[i] += a0;
        y[i + 1] += a1;
        y[i + 2] += a2;
        y[i + 3] += a3;
        i += 4;
    }
    for i in i..n {
        let row = &s[i * n + i..(i + 1) * n];
        let xi = x[i];
        y[i] += row[0] * xi + dot(&row[1..], &x[i + 1..n]);
        axpy(xi, &row[1..], &mut y[i + 1..n]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_a_small_spd_system() {
        // K = [[4, 2, 0.4], [2, 5, 1], [0.4, 1, 3]]
        let full: [f64; 9] = [4.0, 2.0, 0.4, 2.0, 5.0, 1.0, 0.4, 1.0, 3.0];
        let mut lower = full;
        let mut diag: [f64; 3] = [4.0, 5.0, 3.0];
        assert_eq!(cholesky_in_place(&mut lower, &mut diag, 3, 1e-12, 1e-8), 0);
        let rhs: [f64; 3] = [1.0, -2.0, 0.5];
        let mut v = rhs;
        forward_solve(&lower, &diag, 3, &mut v);
        backward_solve(&lower, &diag, 3, &mut v);
        let mut back = [0.0; 3];
        symv_upper(&full, 3, &v, &mut back);
        for i in 0..3 {
            assert!((back[i] - rhs[i]).abs() < 1e-12, "{back:?}");
        }
        // The upper triangle is left alone.
        assert_eq!(lower[1], 2.0);
        assert_eq!(lower[2], 0.4);
    }

    #[test]
    fn blocked_kernels_match_plain_loops() {
        extern crate std;
        use std::vec::Vec;
        for n in [1usize, 4, 5, 8, 11] {
            // K = M Mᵀ + n I, symmetric positive definite.
            let m: Vec<f64> = (0..n * n)
                .map(|i| ((i * 7 + 3) % 11) as f64 / 5.0 - 1.0)
                .collect();
            let mut k = std::vec![0.0; n * n];
            for i in 0..n {
                for j in 0..n {
                    k[i * n + j] = (0..n).map(|r| m[i * n + r] * m[j * n + r]).sum::<f64>()
                        + if i == j { n as f64 } else { 0.0 };
                }
            }
            let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
            let mut y = std::vec![0.0; n];
            symv_upper(&k, n, &x, &mut y);
            for i in 0..n {
                let exact: f64 = (0..n).map(|j| k[i * n + j] * x[j]).sum();
                assert!((y[i] - exact).abs() < 1e-12, "symv n {n}");
            }
            let mut lower = k.clone();
            let mut diag: Vec<f64> = (0..n).map(|i| k[i * n + i]).collect();
            assert_eq!(cholesky_in_place(&mut lower, &mut diag, n, 1e-12, 1e-8), 0);
            let mut v = y.clone();
            forward_solve(&lower, &diag, n, &mut v);
            backward_solve(&lower, &diag, n, &mut v);
            for i in 0..n {
                assert!((v[i] - x[i]).abs() < 1e-10, "solve n {n}: {v:?} vs {x:?}");
            }
        }
    }

    #[test]
    fn dot_handles_remainders() {
        let a: [f64; 7] = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];
        assert_eq!(dot(&a, &a), 140.0);
    }

    #[test]
    fn norm_inf_is_the_largest_magnitude_and_propagates_nan() {
        assert_eq!(norm_inf::<f64>(&[]), 0.0);
        assert_eq!(norm_inf(&[1.0, -3.0, 2.0]), 3.0);
        // NaN wins wherever it stands, after or before a larger entry.
        assert!(norm_inf(&[1.0, f64::NAN, -5.0]).is_nan());
        assert!(norm_inf(&[-5.0, 1.0, f64::NAN]).is_nan());
        assert!(is_nan(f64::NAN) && !is_nan(f64::INFINITY) && !is_nan(0.0));
    }

    /// A pivot that cancels to (almost) nothing is replaced by `replacement · max(|K_ii|, 1)`
    /// and counted; one a little above `threshold · |K_ii|` is kept.
    #[test]
    fn cholesky_replaces_and_counts_the_pivots_lost_to_cancellation() {
        let (threshold, replacement): (f64, f64) = (1e-6, 1e-4);
        for scale in [0.25f64, 4.0] {
            // [[s, s], [s, s]]: the second pivot cancels exactly.
            let mut lower = [scale, scale, scale, scale];
            let mut diag = [scale, scale];
            assert_eq!(
                cholesky_in_place(&mut lower, &mut diag, 2, threshold, replacement),
                1
            );
            let expected = (replacement * scale.max(1.0)).sqrt();
            assert!(
                (diag[1] - expected).abs() < 1e-15,
                "scale {scale}: {}",
                diag[1]
            );
            assert_eq!((diag[0], lower[2]), (scale.sqrt(), scale.sqrt()));
            // [[s, s], [s, s (1 + 2 threshold)]]: the pivot 2 threshold s stays.
            let kept = scale * (1.0 + 2.0 * threshold);
            let mut lower = [scale, scale, scale, kept];
            let mut diag = [scale, kept];
            assert_eq!(
                cholesky_in_place(&mut lower, &mut diag, 2, threshold, replacement),
                0
            );
            let pivot = diag[1] * diag[1];
            assert!((pivot - 2.0 * threshold * scale).abs() < 1e-9 * threshold * scale);
        }
        // A negative or NaN pivot is replaced too.
        let mut lower = [1.0, 2.0, 2.0, 1.0];
        let mut diag = [1.0, 1.0];
        assert_eq!(cholesky_in_place(&mut lower, &mut diag, 2, 1e-12, 1e-8), 1);
        assert_eq!(diag[1], 1e-4);
        // So is the zero pivot of a variable without curvature (a zero row and column, where
        // `threshold · |K_ii|` is 0 too): a kept 0 would divide the solves by zero.
        let mut lower = [4.0, 0.0, 0.0, 0.0];
        let mut diag = [4.0, 0.0];
        assert_eq!(cholesky_in_place(&mut lower, &mut diag, 2, 1e-12, 1e-8), 1);
        assert_eq!(diag, [2.0, 1e-4]);
    }

    /// `symv_upper` leaves `y` as it was for a matrix buffer shorter than `n × n` (no
    /// partial product, no out-of-range read), and reads only the first `n × n` entries of a
    /// longer one.
    #[test]
    fn symv_upper_refuses_a_short_matrix_and_ignores_extra_entries() {
        // S = [[2, 1, 0], [1, 3, 1], [0, 1, 4]] (strict lower part garbage: only the upper
        // triangle is read), then junk past n × n.
        let s = [2.0, 1.0, 0.0, 9.0, 3.0, 1.0, 9.0, 9.0, 4.0, 7.0, 7.0];
        let x = [1.0, -1.0, 2.0];
        let mut y = [5.0; 3];
        symv_upper(&s, 3, &x, &mut y);
        assert_eq!(y, [1.0, 0.0, 7.0]);
        for short in [8, 6, 3] {
            let mut y = [5.0; 3];
            symv_upper(&s[..short], 3, &x, &mut y);
            assert_eq!(y, [5.0; 3], "{short} entries");
        }
    }

    /// A buffer too short for `n × n` factors nothing and reports every pivot.
    #[test]
    fn cholesky_refuses_a_short_buffer() {
        let mut lower = [4.0, 2.0, 2.0];
        let mut diag = [4.0, 5.0];
        assert_eq!(cholesky_in_place(&mut lower, &mut diag, 2, 1e-12, 1e-8), 2);
        assert_eq!((lower, diag), ([4.0, 2.0, 2.0], [4.0, 5.0]));
    }

    /// The transposed forward solve (`k` right-hand sides as the columns of an `n × k`
    /// row-major block, four rows of `L` per pass) solves what `forward_solve` solves one
    /// right-hand side at a time, for sizes on both sides of the four-row blocks.
    #[test]
    fn forward_solve_transposed_solves_each_column() {
        extern crate std;
        use std::vec::Vec;
        for n in [1usize, 3, 4, 5, 8, 9] {
            for k in [1usize, 2, 5] {
                let mut lower: Vec<f64> = (0..n * n)
                    .map(|i| ((i * 5 + 1) % 7) as f64 / 7.0 - 0.4)
                    .collect();
                let diag: Vec<f64> = (0..n).map(|i| 1.0 + i as f64 * 0.3).collect();
                for i in 0..n {
                    for j in i..n {
                        lower[i * n + j] = f64::NAN; // the upper triangle is never read
                    }
                }
                let b: Vec<f64> = (0..n * k).map(|i| (i as f64 * 0.61).cos()).collect();
                let mut vt = b.clone();
                forward_solve_transposed(&lower, &diag, n, k, &mut vt);
                for c in 0..k {
                    let mut column: Vec<f64> = (0..n).map(|i| b[i * k + c]).collect();
                    forward_solve(&lower, &diag, n, &mut column);
                    for i in 0..n {
                        let got = vt[i * k + c];
                        assert!(
                            (got - column[i]).abs() < 1e-12,
                            "n {n} k {k}: {got} vs {}",
                            column[i]
                        );
                    }
                }
            }
        }
    }
}

//! The problem data as borrowed slices, checks on it, and the constraint operator `A_c`.

use super::dims::Dims;
use super::linalg::{axpy, dot, fill, is_nan};
use super::status::DataError;
use nalgebra::RealField;

/// A QCQP borrowed as row-major slices (run-time sizes):
///
/// minimise `½xᵀPx + qᵀx` subject to `A x = b`, `G x ≤ h`, `lower ≤ x ≤ upper`,
/// `½‖L_iᵀx‖² + q_iᵀx + r_i ≤ 0` for `i < n_quad` (that is `P_i = L_i L_iᵀ`).
///
/// `P` is `n × n` row-major; only its diagonal and upper triangle are read. The solver uses the
/// strict lower triangle as scratch for its Cholesky factor and writes the mirror of the upper
/// triangle back before it returns, so a symmetric `P` comes back unchanged.
/// Infinite bounds (`±∞`) mean "no bound".
pub struct ProblemRef<'a, T> {
    /// Sizes.
    pub dims: Dims,
    /// `P`, `n × n`, row-major, symmetric positive semidefinite.
    pub p: &'a mut [T],
    /// Linear cost `q`, length `n`.
    pub q: &'a [T],
    /// `A`, `n_eq × n`, row-major.
    pub a: &'a [T],
    /// `b`, length `n_eq`.
    pub b: &'a [T],
    /// `G`, `n_ineq × n`, row-major.
    pub g: &'a [T],
    /// `h`, length `n_ineq`.
    pub h: &'a [T],
    /// Lower bounds, length `n` (`−∞` for none).
    pub lower: &'a [T],
    /// Upper bounds, length `n` (`+∞` for none).
    pub upper: &'a [T],
    /// Factors `L_i`: `n_quad × rank × n`; `quad_l[(i·rank + k)·n ..][..n]` is column `k` of `L_i`.
    pub quad_l: &'a [T],
    /// Linear terms `q_i`: `n_quad × n`.
    pub quad_q: &'a [T],
    /// Constants `r_i`: `n_quad`.
    pub quad_r: &'a [T],
}

/// The read-only part of a problem (everything but `P`), with the operator `A_c` of the conic form.
#[derive(Clone, Copy)]
pub(crate) struct Constraints<'a, T> {
    pub dims: Dims,
    pub q: &'a [T],
    pub a: &'a [T],
    pub b: &'a [T],
    pub g: &'a [T],
    pub h: &'a [T],
    pub lower: &'a [T],
    pub upper: &'a [T],
    pub quad_l: &'a [T],
    pub quad_q: &'a [T],
    pub quad_r: &'a [T],
    /// Where each cone's data can be nonzero (see [`Support`]); filled by [`Constraints::with_supports`].
    pub supports: [Support; MAX_SUPPORTS],
}

/// Cones whose [`Support`] is recorded; later cones are treated as dense (correct, only slower).
pub(crate) const MAX_SUPPORTS: usize = 32;

/// Where cone `i`'s vectors (`q_i` and the columns of `L_i`) can be nonzero: indices
/// `[0, head) ∪ [tail, end)`. A condensed horizon puts a stage constraint on a prefix of the
/// variables (plus the elastic slack, the last variable), so every product with these vectors
/// can skip the zero gap.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Support {
    head: u32,
    tail: u32,
    end: u32,
}

impl Support {
    /// Unknown: everything may be nonzero (clamped to `n` on use).
    pub const DENSE: Support = Support {
        head: u32::MAX,
        tail: u32::MAX,
        end: u32::MAX,
    };
}

fn check_len<T>(field: &'static str, v: &[T], expected: usize) -> Result<(), DataError> {
    if v.len() == expected {
        Ok(())
    } else {
        Err(DataError::Length { field, expected })
    }
}

fn check_finite<T: RealField + Copy>(field: &'static str, v: &[T]) -> Result<(), DataError> {
    match first_non_finite(v) {
        None => Ok(()),
        Some(index) => Err(DataError::NonFinite { field, index }),
    }
}

/// The index of the first non-finite entry of `v`: [`all_finite`] decides the common case,
/// the scan runs only to name the entry.
fn first_non_finite<T: RealField + Copy>(v: &[T]) -> Option<usize> {
    if all_finite(v) {
        return None;
    }
    v.iter().position(|x| !x.is_finite())
}

/// Whether every entry of `v` is finite, without a branch per entry: `0 · x` is 0 for a
/// finite `x` and NaN for an infinity or a NaN, and a NaN survives any sum. Four running
/// sums so the loop vectorises (the order within each sum does not matter: all terms are 0).
fn all_finite<T: RealField + Copy>(v: &[T]) -> bool {
    let mut acc = [T::zero(); 4];
    let mut chunks = v.chunks_exact(4);
    for c in &mut chunks {
        for (a, x) in acc.iter_mut().zip(c) {
            *a += *x * T::zero();
        }
    }
    for x in chunks.remainder() {
        acc[0] += *x * T::zero();
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) == T::zero()
}

impl<'a, T: RealField + Copy> ProblemRef<'a, T> {
    /// Checks lengths, finiteness (bounds may be infinite) and bound consistency.
    pub fn validate(&self) -> Result<(), DataError> {
        let d = self.dims;
        check_len("P", self.p, d.n * d.n)?;
        check_len("q", self.q, d.n)?;
        check_len("A", self.a, d.n_eq * d.n)?;
        check_len("b", self.b, d.n_eq)?;
        check_len("G", self.g, d.n_ineq * d.n)?;
        check_len("h", self.h, d.n_ineq)?;
        check_len("lower", self.lower, d.n)?;
        check_len("upper", self.upper, d.n)?;
        check_len("quad_l", self.quad_l, d.n_quad * d.rank * d.n)?;
        check_len("quad_q", self.quad_q, d.n_quad * d.n)?;
        check_len("quad_r", self.quad_r, d.n_quad)?;
        // Only the upper triangle of P is read (a bad entry below it is not an error).
        for i in 0..d.n {
            if let Some(j) = first_non_finite(&self.p[i * d.n + i..(i + 1) * d.n]) {
                return Err(DataError::NonFinite {
                    field: "P",
                    index: i * d.n + i + j,
                });
            }
        }
        check_finite("q", self.q)?;
        check_finite("A", self.a)?;
        check_finite("b", self.b)?;
        check_finite("G", self.g)?;
        check_finite("h", self.h)?;
        check_finite("quad_l", self.quad_l)?;
        check_finite("quad_q", self.quad_q)?;
        check_finite("quad_r", self.quad_r)?;
        for (index, (lo, up)) in self.lower.iter().zip(self.upper).enumerate() {
            let bad = is_nan(*lo)
                || is_nan(*up)
                || *lo > *up
                || (!lo.is_finite() && *lo > T::zero())
                || (!up.is_finite() && *up < T::zero());
            if bad {
                return Err(DataError::Bounds { index });
            }
        }
        Ok(())
    }

    pub(crate) fn split(&mut self) -> (&mut [T], Constraints<'_, T>) {
        (
            &mut *self.p,
            Constraints {
                dims: self.dims,
                q: self.q,
                a: self.a,
                b: self.b,
                g: self.g,
                h: self.h,
                lower: self.lower,
                upper: self.upper,
                quad_l: self.quad_l,
                quad_q: self.quad_q,
                quad_r: self.quad_r,
                supports: [Support::DENSE; MAX_SUPPORTS],
            }
            .with_supports(),
        )
    }
}

fn sqrt2<T: RealField + Copy>() -> T {
    nalgebra::convert(core::f64::consts::SQRT_2)
}

impl<T: RealField + Copy> Constraints<'_, T> {
    /// Records the [`Support`] of the first [`MAX_SUPPORTS`] cones (one scan of the data).
    pub fn with_supports(mut self) -> Self {
        let d = self.dims;
        let n = d.n;
        for i in 0..d.n_quad.min(MAX_SUPPORTS) {
            let nonzero = |j: usize| {
                self.q_quad(i)[j] != T::zero()
                    || (0..d.rank).any(|l| self.l_col(i, l)[j] != T::zero())
            };
            // Last nonzero, the start of the run that ends there, and the end of the
            // nonzeros before the gap in front of that run.
            let mut end = n;
            while end > 0 && !nonzero(end - 1) {
                end -= 1;
            }
            let mut tail = end;
            while tail > 0 && nonzero(tail - 1) {
                tail -= 1;
            }
            let mut head = tail;
            while head > 0 && !nonzero(head - 1) {
                head -= 1;
            }
            // Sizes beyond u32 stay dense.
            let narrow = |v: usize| u32::try_from(v).unwrap_or(u32::MAX);
            self.supports[i] = Support {
                head: narrow(head),
                tail: narrow(tail),
                end: narrow(end),
            };
        }
        self
    }

    /// Cone `i`'s support as `(head, tail, end)`: its vectors vanish outside
    /// `[0, head) ∪ [tail, end)`.
    #[inline(always)]
    fn support(&self, i: usize) -> (usize, usize, usize) {
        let n = self.dims.n;
        match self.supports.get(i) {
            Some(s) => {
                let clamp = |v: u32| usize::try_from(v).map_or(n, |v| v.min(n));
                let (head, end) = (clamp(s.head), clamp(s.end));
                let tail = clamp(s.tail).clamp(head, end);
                (head, tail, end)
            }
            None => (n, n, n),
        }
    }

    /// `vᵀx` for a vector `v` of cone `i` (`q_i`, a column of `L_i`, or a combination).
    #[inline(always)]
    pub fn cone_dot(&self, i: usize, v: &[T], x: &[T]) -> T {
        let (head, tail, end) = self.support(i);
        dot(&v[..head], &x[..head]) + dot(&v[tail..end], &x[tail..end])
    }

    /// `y += alpha v` for a vector `v` of cone `i`.
    #[inline(always)]
    pub fn cone_axpy(&self, i: usize, alpha: T, v: &[T], y: &mut [T]) {
        let (head, tail, end) = self.support(i);
        axpy(alpha, &v[..head], &mut y[..head]);
        axpy(alpha, &v[tail..end], &mut y[tail..end]);
    }

    /// `y = alpha v` on cone `i`'s support, 0 elsewhere.
    #[inline]
    pub fn cone_scale(&self, i: usize, alpha: T, v: &[T], y: &mut [T]) {
        let (head, tail, end) = self.support(i);
        fill(y, T::zero());
        for (yj, vj) in y[..head].iter_mut().zip(&v[..head]) {
            *yj = alpha * *vj;
        }
        for (yj, vj) in y[tail..end].iter_mut().zip(&v[tail..end]) {
            *yj = alpha * *vj;
        }
    }

    /// Whether upper-bound row `j` exists (finite bound).
    #[inline]
    pub fn has_upper(&self, j: usize) -> bool {
        self.upper[j].is_finite()
    }
    /// Whether lower-bound row `j` exists (finite bound).
    #[inline]
    pub fn has_lower(&self, j: usize) -> bool {
        self.lower[j].is_finite()
    }
    /// Whether nonnegative-cone row `k` (counted from `ineq_start`) exists.
    #[inline]
    pub fn nonneg_active(&self, k: usize) -> bool {
        let d = self.dims;
        if k < d.n_ineq {
            true
        } else if k < d.n_ineq + d.n {
            self.has_upper(k - d.n_ineq)
        } else {
            self.has_lower(k - d.n_ineq - d.n)
        }
    }
    /// Number of nonnegative rows plus number of cones: the degree `ν` of the cone.
    pub fn degree(&self) -> usize {
        let d = self.dims;
        let bounds = (0..d.n)
            .map(|j| usize::from(self.has_upper(j)) + usize::from(self.has_lower(j)))
            .sum::<usize>();
        d.n_ineq + bounds + d.n_quad
    }
    /// Column `k` of `L_i`.
    #[inline]
    pub fn l_col(&self, i: usize, k: usize) -> &[T] {
        let n = self.dims.n;
        let start = (i * self.dims.rank + k) * n;
        &self.quad_l[start..start + n]
    }
    /// `q_i`.
    #[inline]
    pub fn q_quad(&self, i: usize) -> &[T] {
        let n = self.dims.n;
        &self.quad_q[i * n..(i + 1) * n]
    }

    /// The right-hand side `b_c` of the conic form (0 on absent bound rows).
    pub fn conic_rhs(&self, out: &mut [T]) {
        let d = self.dims;
        let one = T::one();
        out[..d.n_eq].copy_from_slice(self.b);
        out[d.ineq_start()..d.upper_start()].copy_from_slice(self.h);
        for j in 0..d.n {
            out[d.upper_start() + j] = if self.has_upper(j) {
                self.upper[j]
            } else {
                T::zero()
            };
            out[d.lower_start() + j] = if self.has_lower(j) {
                -self.lower[j]
            } else {
                T::zero()
            };
        }
        let sd = d.soc_dim();
        for i in 0..d.n_quad {
            let row = d.soc_start() + i * sd;
            let r = self.quad_r[i];
            for v in &mut out[row..row + sd] {
                *v = T::zero();
            }
            out[row] = one - r;
            out[row + sd - 1] = one + r;
        }
    }

    /// `out = A_c x`.
    pub fn mul(&self, x: &[T], out: &mut [T]) {
        self.mul_linear_rows(x, out);
        self.mul_soc_rows(x, out);
    }

    /// `out = A_c x` on the equality, inequality and bound rows (cone rows of `out` untouched).
    pub fn mul_linear_rows(&self, x: &[T], out: &mut [T]) {
        let d = self.dims;
        let n = d.n;
        for i in 0..d.n_eq {
            out[i] = dot(&self.a[i * n..(i + 1) * n], x);
        }
        self.mul_nonneg_rows(x, out);
    }

    /// `out = A_c x` on the cone rows only (equality rows of `out` untouched).
    pub fn mul_cone_rows(&self, x: &[T], out: &mut [T]) {
        self.mul_nonneg_rows(x, out);
        self.mul_soc_rows(x, out);
    }

    /// `out = A_c x` on the inequality and bound rows only.
    fn mul_nonneg_rows(&self, x: &[T], out: &mut [T]) {
        let d = self.dims;
        let n = d.n;
        for i in 0..d.n_ineq {
            out[d.ineq_start() + i] = dot(&self.g[i * n..(i + 1) * n], x);
        }
        for j in 0..n {
            out[d.upper_start() + j] = if self.has_upper(j) { x[j] } else { T::zero() };
            out[d.lower_start() + j] = if self.has_lower(j) { -x[j] } else { T::zero() };
        }
    }

    /// `out = A_c x` on the second-order-cone rows only (other rows of `out` untouched).
    pub fn mul_soc_rows(&self, x: &[T], out: &mut [T]) {
        let d = self.dims;
        let sd = d.soc_dim();
        let s2 = sqrt2::<T>();
        for i in 0..d.n_quad {
            let row = d.soc_start() + i * sd;
            let gx = self.cone_dot(i, self.q_quad(i), x);
            out[row] = gx;
            for k in 0..d.rank {
                out[row + 1 + k] = -s2 * self.cone_dot(i, self.l_col(i, k), x);
            }
            out[row + sd - 1] = -gx;
        }
    }

    /// `out += A_cᵀ z`, with `z` ignored on absent bound rows.
    pub fn mul_t_add(&self, z: &[T], out: &mut [T]) {
        let d = self.dims;
        let n = d.n;
        for i in 0..d.n_eq {
            axpy(z[i], &self.a[i * n..(i + 1) * n], out);
        }
        for i in 0..d.n_ineq {
            axpy(z[d.ineq_start() + i], &self.g[i * n..(i + 1) * n], out);
        }
        for j in 0..n {
            if self.has_upper(j) {
                out[j] += z[d.upper_start() + j];
            }
            if self.has_lower(j) {
                out[j] -= z[d.lower_start() + j];
            }
        }
        let sd = d.soc_dim();
        let s2 = sqrt2::<T>();
        for i in 0..d.n_quad {
            let row = d.soc_start() + i * sd;
            self.cone_axpy(i, z[row] - z[row + sd - 1], self.q_quad(i), out);
            for k in 0..d.rank {
                self.cone_axpy(i, -s2 * z[row + 1 + k], self.l_col(i, k), out);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DIMS: Dims = Dims {
        n: 4,
        n_eq: 1,
        n_ineq: 1,
        n_quad: 2,
        rank: 2,
    };

    /// `validate` of valid data (n = 4, one equality, one inequality, two rank-2 cones) with
    /// `field` one entry longer than the sizes say (`None`: none) and variable 1's bounds set
    /// to `bounds`.
    fn validate_with(field: Option<&str>, bounds: (f64, f64)) -> Result<(), DataError> {
        // Every field is a prefix of one long buffer of the right kind of values.
        let mut p = [0.0; 17];
        for i in 0..4 {
            p[i * 4 + i] = 1.0;
        }
        let ones = [1.0; 17];
        let lower = [f64::NEG_INFINITY, bounds.0, 0.5, -2.0, 0.0];
        let upper = [f64::INFINITY, bounds.1, 0.5, f64::INFINITY, 1.0];
        let r = [-1.0; 3];
        let len = |name: &str, n: usize| n + usize::from(field == Some(name));
        ProblemRef {
            dims: DIMS,
            p: &mut p[..len("P", 16)],
            q: &ones[..len("q", 4)],
            a: &ones[..len("A", 4)],
            b: &ones[..len("b", 1)],
            g: &ones[..len("G", 4)],
            h: &ones[..len("h", 1)],
            lower: &lower[..len("lower", 4)],
            upper: &upper[..len("upper", 4)],
            quad_l: &ones[..len("quad_l", 16)],
            quad_q: &ones[..len("quad_q", 8)],
            quad_r: &r[..len("quad_r", 2)],
        }
        .validate()
    }

    #[test]
    fn validate_names_each_field_of_the_wrong_length() {
        assert_eq!(validate_with(None, (-1.0, 1.0)), Ok(()));
        let fields = [
            ("P", 16),
            ("q", 4),
            ("A", 4),
            ("b", 1),
            ("G", 4),
            ("h", 1),
            ("lower", 4),
            ("upper", 4),
            ("quad_l", 16),
            ("quad_q", 8),
            ("quad_r", 2),
        ];
        for (field, expected) in fields {
            assert_eq!(
                validate_with(Some(field), (-1.0, 1.0)),
                Err(DataError::Length { field, expected }),
                "{field}"
            );
        }
    }

    #[test]
    fn validate_refuses_each_kind_of_inconsistent_bound_by_index() {
        let (inf, nan) = (f64::INFINITY, f64::NAN);
        for (lower, upper) in [
            (nan, 1.0),
            (-1.0, nan),
            (1.0, -1.0),
            (inf, inf),
            (-inf, -inf),
        ] {
            assert_eq!(
                validate_with(None, (lower, upper)),
                Err(DataError::Bounds { index: 1 }),
                "lower {lower}, upper {upper}"
            );
        }
        // A fixed variable, a free one, and one-sided bounds are consistent.
        for (lower, upper) in [(0.5, 0.5), (-inf, inf), (-inf, 0.0), (0.0, inf)] {
            assert_eq!(
                validate_with(None, (lower, upper)),
                Ok(()),
                "{lower}, {upper}"
            );
        }
    }

    #[test]
    fn all_finite_is_false_exactly_when_some_entry_is_infinite_or_nan() {
        // Lengths that exercise the four running sums and the remainder.
        for len in 0..10 {
            let finite: [f64; 10] = core::array::from_fn(|i| 1.5 + i as f64);
            assert!(all_finite(&finite[..len]), "length {len}");
            for at in 0..len {
                for bad in [f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
                    let mut v = finite;
                    v[at] = bad;
                    assert!(!all_finite(&v[..len]), "length {len}, {bad} at {at}");
                    assert_eq!(first_non_finite(&v[..len]), Some(at));
                }
            }
        }
    }

    #[test]
    fn supports_skip_exactly_the_gap_in_front_of_the_last_run() {
        // Four cones over n = 8 (rank 2); the nonzeros of q_i and of either column of L_i.
        let n = 8;
        let patterns: [(&[usize], &[usize]); 4] = [
            // A prefix and the last variable (a condensed stage and the slack): q only.
            (&[0, 1, 7], &[]),
            // L only, a prefix: no gap, nothing after it.
            (&[], &[0, 1, 2]),
            // Nothing at all.
            (&[], &[]),
            // q and L together: {1} then a gap, then {4, 5}.
            (&[1], &[4, 5]),
        ];
        let mut quad_q = [0.0; 32];
        let mut quad_l = [0.0; 64];
        for (i, (q_nz, l_nz)) in patterns.iter().enumerate() {
            for &j in *q_nz {
                quad_q[i * n + j] = 1.0 + j as f64;
            }
            for &j in *l_nz {
                // Only the second column, so the first is zero there.
                quad_l[(i * 2 + 1) * n + j] = -2.0 + j as f64 * 0.1;
            }
        }
        let mut p = [0.0; 64];
        let (zeros, r) = ([0.0; 8], [-1.0; 4]);
        let (lower, upper) = ([f64::NEG_INFINITY; 8], [f64::INFINITY; 8]);
        let mut problem = ProblemRef {
            dims: Dims {
                n,
                n_eq: 0,
                n_ineq: 0,
                n_quad: 4,
                rank: 2,
            },
            p: &mut p,
            q: &zeros,
            a: &[],
            b: &[],
            g: &[],
            h: &[],
            lower: &lower,
            upper: &upper,
            quad_l: &quad_l,
            quad_q: &quad_q,
            quad_r: &r,
        };
        let (_, con) = problem.split();
        let expected = [(2, 7, 8), (0, 0, 3), (0, 0, 0), (2, 4, 6)];
        let x: [f64; 8] = core::array::from_fn(|j| 0.3 * j as f64 - 1.0);
        for (i, want) in expected.iter().enumerate() {
            assert_eq!(con.support(i), *want, "cone {i}");
            // The products over the support are the dense ones.
            for v in [con.q_quad(i), con.l_col(i, 0), con.l_col(i, 1)] {
                assert_eq!(con.cone_dot(i, v, &x), dot(v, &x), "cone {i}");
                let (mut y, mut dense) = ([1.0; 8], [1.0; 8]);
                con.cone_axpy(i, 0.5, v, &mut y);
                axpy(0.5, v, &mut dense);
                assert_eq!(y, dense, "cone {i}");
            }
        }
    }
}

/// Problems shared by the unit tests of the solver's parts.
#[cfg(test)]
pub(crate) mod fixtures {
    use super::ProblemRef;
    use crate::qcqp::dims::Dims;

    /// `min ½‖x‖² + 0.5 x₀ − 0.5 x₁` s.t. `−1 ≤ x ≤ 1` and two quadratic constraints
    /// `½ x_i² ≤ 1` (`L_i = e_i`, rank 1, `q_i = 0`, `r_i = −1`): rows `[upper (2), lower (2),
    /// cone 0 (3), cone 1 (3)]`, `m = 10`.
    pub(crate) struct TwoCones {
        p: [f64; 4],
    }

    impl TwoCones {
        pub(crate) const DIMS: Dims = Dims {
            n: 2,
            n_eq: 0,
            n_ineq: 0,
            n_quad: 2,
            rank: 1,
        };

        pub(crate) fn new() -> Self {
            Self {
                p: [1.0, 0.0, 0.0, 1.0],
            }
        }

        /// The problem (its `P` borrowed mutably, as the solver takes it).
        pub(crate) fn problem(&mut self) -> ProblemRef<'_, f64> {
            ProblemRef {
                dims: Self::DIMS,
                p: &mut self.p,
                q: &[0.5, -0.5],
                a: &[],
                b: &[],
                g: &[],
                h: &[],
                lower: &[-1.0, -1.0],
                upper: &[1.0, 1.0],
                quad_l: &[1.0, 0.0, 0.0, 1.0],
                quad_q: &[0.0; 4],
                quad_r: &[-1.0, -1.0],
            }
        }
    }

    /// `min x₀² + 1.5 x₁² + x₀ − 4 x₁` s.t. `x₀ + x₁ = 0.5`, `−1 ≤ x ≤ 1`: `n = 2`, one
    /// equality and box bounds, so `m = 5` rows (`[A; I; −I]`).
    pub(crate) struct BoxedEquality {
        p: [f64; 4],
    }

    impl BoxedEquality {
        pub(crate) const DIMS: Dims = Dims {
            n: 2,
            n_eq: 1,
            n_ineq: 0,
            n_quad: 0,
            rank: 0,
        };

        /// `q`, for references computed by hand.
        pub(crate) const Q: [f64; 2] = [1.0, -4.0];

        pub(crate) fn new() -> Self {
            Self {
                p: [2.0, 0.0, 0.0, 3.0],
            }
        }

        /// The problem (its `P` borrowed mutably, as the solver takes it).
        pub(crate) fn problem(&mut self) -> ProblemRef<'_, f64> {
            ProblemRef {
                dims: Self::DIMS,
                p: &mut self.p,
                q: &Self::Q,
                a: &[1.0, 1.0],
                b: &[0.5],
                g: &[],
                h: &[],
                lower: &[-1.0, -1.0],
                upper: &[1.0, 1.0],
                quad_l: &[],
                quad_q: &[],
                quad_r: &[],
            }
        }
    }
}

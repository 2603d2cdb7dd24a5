//! The scalar bound of the control algorithms, and small helpers that avoid the name clashes
//! between [`crate::scalar::Scalar`] and `nalgebra::RealField` (both define `sin`, `sqrt`, …).

use crate::scalar::Scalar;
use nalgebra::RealField;

/// A real scalar usable by the control algorithms: nalgebra's `RealField` (for matrix kernels)
/// plus the model's [`Scalar`] (so the generated dynamics evaluate in it). `f32` and `f64`.
pub trait Real: RealField + Scalar + Copy {}

impl<T: RealField + Scalar + Copy> Real for T {}

/// The constant `value` in `T`.
#[inline]
pub fn lit<T: Real>(value: f64) -> T {
    <T as Scalar>::from_f64(value)
}

/// `|x|`.
#[inline]
pub fn abs<T: Real>(x: T) -> T {
    if x < lit(0.0) {
        -x
    } else {
        x
    }
}

/// `√x` (NaN for negative `x`).
#[inline]
pub fn sqrt<T: Real>(x: T) -> T {
    <T as Scalar>::sqrt(x)
}

/// True when `x` is neither NaN nor infinite.
#[inline]
pub fn is_finite<T: Real>(x: T) -> bool {
    <T as Scalar>::real(x).is_finite()
}

/// True when every entry of `m` is finite (over the storage slice: nalgebra's `iter` steps a
/// strided iterator entry by entry, several times slower on these small fixed matrices).
pub fn all_finite<T: Real, const R: usize, const C: usize>(m: &nalgebra::SMatrix<T, R, C>) -> bool {
    m.as_slice().iter().all(|x| is_finite(*x))
}

/// Sets every entry of `m` to `value` in one contiguous pass (a `memset` for zero), where
/// nalgebra's `fill` walks its strided iterator: on the condensed QCQP's matrices that was
/// several µs per plan.
#[inline]
pub fn fill<T: Real, const R: usize, const C: usize>(m: &mut nalgebra::SMatrix<T, R, C>, value: T) {
    m.as_mut_slice().fill(value);
}

/// Machine epsilon of `T` (`f64::EPSILON` or `f32::EPSILON`).
#[inline]
pub fn epsilon<T: Real>() -> T {
    T::default_epsilon()
}

/// `x ≥ 0`, false for NaN (reads better than `!(x < 0)` and is NaN-safe).
#[inline]
pub fn is_nonnegative<T: Real>(x: T) -> bool {
    matches!(
        x.partial_cmp(&lit(0.0)),
        Some(core::cmp::Ordering::Greater | core::cmp::Ordering::Equal)
    )
}

/// `x > 0`, false for NaN.
#[inline]
pub fn is_positive<T: Real>(x: T) -> bool {
    matches!(x.partial_cmp(&lit(0.0)), Some(core::cmp::Ordering::Greater))
}

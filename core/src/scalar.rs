//! The minimal scalar the generated dynamics are written against.
//!
//! Generated code only needs arithmetic and `sin`, `cos`, `sqrt`. Keeping the trait this small
//! lets the same code run on `f32`, `f64` and on forward-mode [`Dual`] numbers, which is how
//! exact derivatives of the dynamics are obtained (no finite differences).

mod f32_trig;

use core::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// Arithmetic plus the three transcendental functions the dynamics use.
pub trait Scalar:
    nalgebra::Scalar
    + Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
{
    /// Converts a constant (generated code writes its constants as `f64` literals).
    fn from_f64(value: f64) -> Self;
    /// The additive identity.
    fn zero() -> Self {
        Self::from_f64(0.0)
    }
    /// The multiplicative identity.
    fn one() -> Self {
        Self::from_f64(1.0)
    }
    /// Multiplication by a constant (generated code scales by its folded-in geometry this way;
    /// for duals it skips the product rule's zero half).
    #[inline]
    fn scale(self, factor: f64) -> Self {
        self * Self::from_f64(factor)
    }
    /// Sine.
    fn sin(self) -> Self;
    /// Cosine.
    fn cos(self) -> Self;
    /// Sine and cosine together (one range reduction where the implementation shares it).
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        (self.sin(), self.cos())
    }
    /// Square root.
    fn sqrt(self) -> Self;
    /// The real (non-derivative) part, as `f64`, for checks such as finiteness.
    fn real(self) -> f64;
}

impl Scalar for f64 {
    #[inline]
    fn from_f64(value: f64) -> Self {
        value
    }
    #[inline]
    fn sin(self) -> Self {
        libm::sin(self)
    }
    #[inline]
    fn cos(self) -> Self {
        libm::cos(self)
    }
    /// `libm::sincos`: one range reduction, the same kernels as `sin` and `cos`.
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        libm::sincos(self)
    }
    #[inline]
    fn sqrt(self) -> Self {
        libm::sqrt(self)
    }
    #[inline]
    fn real(self) -> f64 {
        self
    }
}

/// `sin`/`cos` are computed in `f32` (Cody–Waite reduction and polynomials; absolute error
/// ≤ 1e-7 for `|x| ≤ 4e8`, NaN for NaN and infinities): `libm::sinf`/`cosf` work in `f64`,
/// which is software on single-precision FPUs such as the Cortex-M4F's.
impl Scalar for f32 {
    #[inline]
    fn from_f64(value: f64) -> Self {
        value as f32
    }
    #[inline]
    fn sin(self) -> Self {
        f32_trig::sin_cos(self).0
    }
    #[inline]
    fn cos(self) -> Self {
        f32_trig::sin_cos(self).1
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        f32_trig::sin_cos(self)
    }
    #[inline]
    fn sqrt(self) -> Self {
        libm::sqrtf(self)
    }
    #[inline]
    fn real(self) -> f64 {
        self as f64
    }
}

/// A forward-mode dual number with `N` derivative directions: `value + Σ deriv[k] ε_k`.
///
/// Evaluating a function on duals seeded with `deriv = e_k` gives its value and its exact
/// partial derivatives in one pass.
///
/// With the crate feature `compact-duals` the arithmetic and `sin`/`cos`/`sqrt` are not inlined:
/// the generated model then calls one copy of each operation instead of repeating its `N`-lane
/// loop at every use, which shrinks firmware several-fold (see `reports/firmware.md`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<S, const N: usize> {
    /// The value.
    pub value: S,
    /// The derivative along each seeded direction.
    pub deriv: [S; N],
}

impl<S: Scalar, const N: usize> Dual<S, N> {
    /// A constant (all derivatives zero).
    #[inline(always)]
    pub fn constant(value: S) -> Self {
        Self {
            value,
            deriv: [S::zero(); N],
        }
    }

    /// A variable seeded along direction `k` (derivative 1 there, 0 elsewhere).
    /// An out-of-range `k` gives a constant.
    #[inline(always)]
    pub fn variable(value: S, k: usize) -> Self {
        let mut d = Self::constant(value);
        if let Some(slot) = d.deriv.get_mut(k) {
            *slot = S::one();
        }
        d
    }

    // The kernels below take their operands by reference so that, when they are out of line
    // (`compact-duals`), callers pass addresses instead of copying `N + 1` lanes per operand.

    #[inline(always)]
    fn chain(&self, value: S, slope: S) -> Self {
        let mut deriv = self.deriv;
        for d in deriv.iter_mut() {
            *d *= slope;
        }
        Self { value, deriv }
    }

    #[cfg_attr(feature = "compact-duals", inline(never))]
    #[cfg_attr(not(feature = "compact-duals"), inline(always))]
    fn add_ref(&self, rhs: &Self) -> Self {
        let mut out = *self;
        out.value += rhs.value;
        for (a, b) in out.deriv.iter_mut().zip(rhs.deriv.iter()) {
            *a += *b;
        }
        out
    }

    #[cfg_attr(feature = "compact-duals", inline(never))]
    #[cfg_attr(not(feature = "compact-duals"), inline(always))]
    fn sub_ref(&self, rhs: &Self) -> Self {
        let mut out = *self;
        out.value -= rhs.value;
        for (a, b) in out.deriv.iter_mut().zip(rhs.deriv.iter()) {
            *a -= *b;
        }
        out
    }

    #[cfg_attr(feature = "compact-duals", inline(never))]
    #[cfg_attr(not(feature = "compact-duals"), inline(always))]
    fn mul_ref(&self, rhs: &Self) -> Self {
        let mut out = *self;
        for (a, b) in out.deriv.iter_mut().zip(rhs.deriv.iter()) {
            *a = *a * rhs.value + self.value * *b;
        }
        out.value = self.value * rhs.value;
        out
    }

    #[cfg_attr(feature = "compact-duals", inline(never))]
    #[cfg_attr(not(feature = "compact-duals"), inline(always))]
    fn div_ref(&self, rhs: &Self) -> Self {
        let inv = S::one() / rhs.value;
        let value = self.value * inv;
        let mut out = *self;
        for (a, b) in out.deriv.iter_mut().zip(rhs.deriv.iter()) {
            *a = (*a - value * *b) * inv;
        }
        out.value = value;
        out
    }

    #[cfg_attr(feature = "compact-duals", inline(never))]
    #[cfg_attr(not(feature = "compact-duals"), inline(always))]
    fn neg_ref(&self) -> Self {
        let mut out = *self;
        out.value = -out.value;
        for a in out.deriv.iter_mut() {
            *a = -*a;
        }
        out
    }

    /// Scales by a factor already converted to `S` (the conversion stays at the call site,
    /// where the factor is a constant).
    #[cfg_attr(feature = "compact-duals", inline(never))]
    #[cfg_attr(not(feature = "compact-duals"), inline(always))]
    fn scale_ref(&self, factor: S) -> Self {
        let mut out = *self;
        out.value *= factor;
        for d in out.deriv.iter_mut() {
            *d *= factor;
        }
        out
    }

    #[cfg_attr(feature = "compact-duals", inline(never))]
    #[cfg_attr(not(feature = "compact-duals"), inline(always))]
    fn sin_ref(&self) -> Self {
        let (sin, cos) = self.value.sin_cos();
        self.chain(sin, cos)
    }

    #[cfg_attr(feature = "compact-duals", inline(never))]
    #[cfg_attr(not(feature = "compact-duals"), inline(always))]
    fn cos_ref(&self) -> Self {
        let (sin, cos) = self.value.sin_cos();
        self.chain(cos, -sin)
    }

    #[cfg_attr(feature = "compact-duals", inline(never))]
    #[cfg_attr(not(feature = "compact-duals"), inline(always))]
    fn sin_cos_ref(&self) -> (Self, Self) {
        let (sin, cos) = self.value.sin_cos();
        (self.chain(sin, cos), self.chain(cos, -sin))
    }

    #[cfg_attr(feature = "compact-duals", inline(never))]
    #[cfg_attr(not(feature = "compact-duals"), inline(always))]
    fn sqrt_ref(&self) -> Self {
        let root = self.value.sqrt();
        self.chain(root, S::one() / (S::from_f64(2.0) * root))
    }
}

impl<S: Scalar, const N: usize> Add for Dual<S, N> {
    type Output = Self;
    #[inline(always)]
    fn add(self, rhs: Self) -> Self {
        self.add_ref(&rhs)
    }
}

impl<S: Scalar, const N: usize> Sub for Dual<S, N> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, rhs: Self) -> Self {
        self.sub_ref(&rhs)
    }
}

impl<S: Scalar, const N: usize> Mul for Dual<S, N> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, rhs: Self) -> Self {
        self.mul_ref(&rhs)
    }
}

impl<S: Scalar, const N: usize> Div for Dual<S, N> {
    type Output = Self;
    #[inline(always)]
    fn div(self, rhs: Self) -> Self {
        self.div_ref(&rhs)
    }
}

impl<S: Scalar, const N: usize> Neg for Dual<S, N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.neg_ref()
    }
}

impl<S: Scalar, const N: usize> AddAssign for Dual<S, N> {
    #[inline(always)]
    fn add_assign(&mut self, rhs: Self) {
        *self = self.add_ref(&rhs);
    }
}

impl<S: Scalar, const N: usize> SubAssign for Dual<S, N> {
    #[inline(always)]
    fn sub_assign(&mut self, rhs: Self) {
        *self = self.sub_ref(&rhs);
    }
}

impl<S: Scalar, const N: usize> MulAssign for Dual<S, N> {
    #[inline(always)]
    fn mul_assign(&mut self, rhs: Self) {
        *self = self.mul_ref(&rhs);
    }
}

impl<S: Scalar, const N: usize> Scalar for Dual<S, N> {
    #[inline(always)]
    fn from_f64(value: f64) -> Self {
        Self::constant(S::from_f64(value))
    }
    #[inline(always)]
    fn scale(self, factor: f64) -> Self {
        self.scale_ref(S::from_f64(factor))
    }
    #[inline(always)]
    fn sin(self) -> Self {
        self.sin_ref()
    }
    #[inline(always)]
    fn cos(self) -> Self {
        self.cos_ref()
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        self.sin_cos_ref()
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        self.sqrt_ref()
    }
    #[inline(always)]
    fn real(self) -> f64 {
        self.value.real()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dual_product_and_chain_rules_match_closed_form() {
        // f(x, y) = sin(x) * y / sqrt(x) at (0.7, 1.3)
        let x = Dual::<f64, 2>::variable(0.7, 0);
        let y = Dual::<f64, 2>::variable(1.3, 1);
        let f = x.sin() * y / x.sqrt();
        let (xv, yv) = (0.7f64, 1.3f64);
        let dfdx = yv * (xv.cos() / xv.sqrt() - 0.5 * xv.sin() * xv.powf(-1.5));
        let dfdy = xv.sin() / xv.sqrt();
        assert!((f.value - xv.sin() * yv / xv.sqrt()).abs() < 1e-15);
        assert!((f.deriv[0] - dfdx).abs() < 1e-14);
        assert!((f.deriv[1] - dfdy).abs() < 1e-14);
    }
}

//! The minimal scalar the generated dynamics are written against.
//!
//! Generated code only needs arithmetic and `sin`, `cos`, `sqrt`. Keeping the trait this small
//! lets the same code run on `f32`, `f64` and on forward-mode [`Dual`] numbers, which is how
//! exact derivatives of the dynamics are obtained (no finite differences).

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
    #[inline]
    fn sqrt(self) -> Self {
        libm::sqrt(self)
    }
    #[inline]
    fn real(self) -> f64 {
        self
    }
}

impl Scalar for f32 {
    #[inline]
    fn from_f64(value: f64) -> Self {
        value as f32
    }
    #[inline]
    fn sin(self) -> Self {
        libm::sinf(self)
    }
    #[inline]
    fn cos(self) -> Self {
        libm::cosf(self)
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

    #[inline(always)]
    fn chain(self, value: S, slope: S) -> Self {
        let mut deriv = self.deriv;
        for d in deriv.iter_mut() {
            *d *= slope;
        }
        Self { value, deriv }
    }
}

impl<S: Scalar, const N: usize> Add for Dual<S, N> {
    type Output = Self;
    #[inline(always)]
    fn add(mut self, rhs: Self) -> Self {
        self.value += rhs.value;
        for (a, b) in self.deriv.iter_mut().zip(rhs.deriv.iter()) {
            *a += *b;
        }
        self
    }
}

impl<S: Scalar, const N: usize> Sub for Dual<S, N> {
    type Output = Self;
    #[inline(always)]
    fn sub(mut self, rhs: Self) -> Self {
        self.value -= rhs.value;
        for (a, b) in self.deriv.iter_mut().zip(rhs.deriv.iter()) {
            *a -= *b;
        }
        self
    }
}

impl<S: Scalar, const N: usize> Mul for Dual<S, N> {
    type Output = Self;
    #[inline(always)]
    fn mul(mut self, rhs: Self) -> Self {
        for (a, b) in self.deriv.iter_mut().zip(rhs.deriv.iter()) {
            *a = *a * rhs.value + self.value * *b;
        }
        self.value *= rhs.value;
        self
    }
}

impl<S: Scalar, const N: usize> Div for Dual<S, N> {
    type Output = Self;
    #[inline(always)]
    fn div(mut self, rhs: Self) -> Self {
        let inv = S::one() / rhs.value;
        let value = self.value * inv;
        for (a, b) in self.deriv.iter_mut().zip(rhs.deriv.iter()) {
            *a = (*a - value * *b) * inv;
        }
        self.value = value;
        self
    }
}

impl<S: Scalar, const N: usize> Neg for Dual<S, N> {
    type Output = Self;
    #[inline(always)]
    fn neg(mut self) -> Self {
        self.value = -self.value;
        for a in self.deriv.iter_mut() {
            *a = -*a;
        }
        self
    }
}

impl<S: Scalar, const N: usize> AddAssign for Dual<S, N> {
    #[inline(always)]
    fn add_assign(&mut self, rhs: Self) {
        *self = *self + rhs;
    }
}

impl<S: Scalar, const N: usize> SubAssign for Dual<S, N> {
    #[inline(always)]
    fn sub_assign(&mut self, rhs: Self) {
        *self = *self - rhs;
    }
}

impl<S: Scalar, const N: usize> MulAssign for Dual<S, N> {
    #[inline(always)]
    fn mul_assign(&mut self, rhs: Self) {
        *self = *self * rhs;
    }
}

impl<S: Scalar, const N: usize> Scalar for Dual<S, N> {
    #[inline(always)]
    fn from_f64(value: f64) -> Self {
        Self::constant(S::from_f64(value))
    }
    #[inline(always)]
    fn scale(mut self, factor: f64) -> Self {
        self.value = self.value.scale(factor);
        for d in self.deriv.iter_mut() {
            *d = d.scale(factor);
        }
        self
    }
    #[inline(always)]
    fn sin(self) -> Self {
        self.chain(self.value.sin(), self.value.cos())
    }
    #[inline(always)]
    fn cos(self) -> Self {
        self.chain(self.value.cos(), -self.value.sin())
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        let root = self.value.sqrt();
        self.chain(root, S::one() / (S::from_f64(2.0) * root))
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

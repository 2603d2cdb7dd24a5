//! The owning front with compile-time sizes (no heap): what the firmware and the MPC use.

use super::dims::{workspace_len, Dims};
use super::ipm::{solve, Start};
use super::problem::ProblemRef;
use super::settings::Settings;
use super::status::{DataError, Info};
use super::workspace::Workspace;
use nalgebra::RealField;

/// A QCQP with its solver workspace, all in fixed-size arrays:
///
/// minimise `½xᵀPx + qᵀx` s.t. `A x = b`, `G x ≤ h`, `lower ≤ x ≤ upper`,
/// `½‖L_iᵀx‖² + q_iᵀx + r_i ≤ 0` (`P_i = L_i L_iᵀ`).
///
/// Sizes: `N` variables, `NE` equalities, `NI` general inequality rows, `NQ` quadratic
/// constraints of rank at most `R` (unused columns of `L_i` stay zero), and the workspace length
/// `W = workspace_len(N, NE, NI, NQ, R)` (checked at compile time; the [`crate::qcqp_type`]
/// macro writes it for you).
///
/// Fill the public problem fields in place, call [`Qcqp::solve`], read [`Qcqp::x`] and the
/// multipliers. Memory: `size_of::<T>()` times
/// `N² + NE·N + NI·N + NQ·R·N + NQ·N + 4N + NE + NI + NQ` (problem) plus
/// `W = workspace_len(N, NE, NI, NQ, R)` (workspace, see [`workspace_len`]).
///
/// The struct is large; on a microcontroller keep it in a `static` (an all-zero bit pattern is
/// a valid value, e.g. `MaybeUninit::zeroed()`, then call [`Qcqp::clear`]) rather than on the stack.
pub struct Qcqp<
    T,
    const N: usize,
    const NE: usize,
    const NI: usize,
    const NQ: usize,
    const R: usize,
    const W: usize,
> {
    /// `P` (symmetric PSD; only the diagonal and upper triangle are read; see [`ProblemRef`]).
    pub p: [[T; N]; N],
    /// Linear cost.
    pub q: [T; N],
    /// Equality matrix rows.
    pub a: [[T; N]; NE],
    /// Equality right-hand side.
    pub b: [T; NE],
    /// General inequality rows (`G x ≤ h`).
    pub g: [[T; N]; NI],
    /// General inequality right-hand side.
    pub h: [T; NI],
    /// Lower bounds (`−∞`: none).
    pub lower: [T; N],
    /// Upper bounds (`+∞`: none).
    pub upper: [T; N],
    /// `quad_l[i][k]` is column `k` of `L_i`.
    pub quad_l: [[[T; N]; R]; NQ],
    /// `q_i`.
    pub quad_q: [[T; N]; NQ],
    /// `r_i`.
    pub quad_r: [T; NQ],
    work: [T; W],
}

impl<
        T: RealField + Copy,
        const N: usize,
        const NE: usize,
        const NI: usize,
        const NQ: usize,
        const R: usize,
        const W: usize,
    > Qcqp<T, N, NE, NI, NQ, R, W>
{
    const CHECK_W: () = assert!(
        W == workspace_len(N, NE, NI, NQ, R),
        "W must equal workspace_len(N, NE, NI, NQ, R)"
    );

    /// The dimensions.
    pub const DIMS: Dims = Dims {
        n: N,
        n_eq: NE,
        n_ineq: NI,
        n_quad: NQ,
        rank: R,
    };

    /// A problem with all data zero and no bounds (returned by value: prefer [`Qcqp::clear`] on a
    /// `static` for large sizes on small stacks).
    pub fn new() -> Self {
        #[allow(clippy::let_unit_value)]
        let () = Self::CHECK_W;
        let z = T::zero();
        let mut this = Qcqp {
            p: [[z; N]; N],
            q: [z; N],
            a: [[z; N]; NE],
            b: [z; NE],
            g: [[z; N]; NI],
            h: [z; NI],
            lower: [z; N],
            upper: [z; N],
            quad_l: [[[z; N]; R]; NQ],
            quad_q: [[z; N]; NQ],
            quad_r: [z; NQ],
            work: [z; W],
        };
        this.clear_bounds();
        this
    }

    /// Zeroes all problem data and removes all bounds, in place.
    pub fn clear(&mut self) {
        let z = T::zero();
        for row in self
            .p
            .iter_mut()
            .chain(self.a.iter_mut())
            .chain(self.g.iter_mut())
        {
            row.fill(z);
        }
        self.q.fill(z);
        self.b.fill(z);
        self.h.fill(z);
        for l in self.quad_l.iter_mut() {
            for col in l.iter_mut() {
                col.fill(z);
            }
        }
        for row in self.quad_q.iter_mut() {
            row.fill(z);
        }
        self.quad_r.fill(z);
        self.clear_bounds();
    }

    /// Sets `lower = −∞`, `upper = +∞`.
    pub fn clear_bounds(&mut self) {
        let inf = T::one() / T::zero();
        self.lower.fill(-inf);
        self.upper.fill(inf);
    }

    /// Solves in place. The primal point is then [`Qcqp::x`]; multipliers via the accessors.
    pub fn solve(&mut self, settings: &Settings<T>, start: Start) -> Result<Info<T>, DataError> {
        #[allow(clippy::let_unit_value)]
        let () = Self::CHECK_W;
        let mut problem = ProblemRef {
            dims: Self::DIMS,
            p: self.p.as_flattened_mut(),
            q: &self.q,
            a: self.a.as_flattened(),
            b: &self.b,
            g: self.g.as_flattened(),
            h: &self.h,
            lower: &self.lower,
            upper: &self.upper,
            quad_l: self.quad_l.as_flattened().as_flattened(),
            quad_q: self.quad_q.as_flattened(),
            quad_r: &self.quad_r,
        };
        let mut ws = Workspace::from_buffer(Self::DIMS, &mut self.work)?;
        solve(&mut problem, &mut ws, settings, start)
    }

    /// The workspace (solution and multiplier accessors, warm-start setters).
    pub fn workspace(&mut self) -> Workspace<'_, T> {
        Workspace {
            dims: Self::DIMS,
            buf: &mut self.work,
        }
    }
    /// Primal point (solution after a solve; starting point for a warm start).
    pub fn x(&self) -> &[T] {
        &self.work[..N]
    }
    /// Mutable primal point (to set a warm start).
    pub fn x_mut(&mut self) -> &mut [T] {
        &mut self.work[..N]
    }
    /// Conic duals, layout of [`Dims`] (`[eq | ineq | upper | lower | cones]`).
    pub fn z(&self) -> &[T] {
        let start = super::dims::N_VECTORS * N;
        &self.work[start..start + Self::DIMS.m()]
    }
    /// Mutable conic duals (to set a warm start with [`Start::WarmPrimalDual`]).
    pub fn z_mut(&mut self) -> &mut [T] {
        let start = super::dims::N_VECTORS * N;
        &mut self.work[start..start + Self::DIMS.m()]
    }
    /// Multipliers of `A x = b`.
    pub fn eq_multipliers(&self) -> &[T] {
        &self.z()[..NE]
    }
    /// Multipliers of `G x ≤ h`.
    pub fn ineq_multipliers(&self) -> &[T] {
        &self.z()[NE..NE + NI]
    }
    /// Multipliers of `x ≤ upper`.
    pub fn upper_multipliers(&self) -> &[T] {
        &self.z()[NE + NI..NE + NI + N]
    }
    /// Multipliers of `lower ≤ x`.
    pub fn lower_multipliers(&self) -> &[T] {
        &self.z()[NE + NI + N..NE + NI + 2 * N]
    }
    /// Multiplier `λ_i` of quadratic constraint `i` (`None` if out of range).
    pub fn quad_multiplier(&self, i: usize) -> Option<T> {
        if i >= NQ {
            return None;
        }
        let row = Self::DIMS.soc_start() + i * (R + 2);
        let z = self.z();
        Some(z[row] - z[row + R + 1])
    }
}

impl<
        T: RealField + Copy,
        const N: usize,
        const NE: usize,
        const NI: usize,
        const NQ: usize,
        const R: usize,
        const W: usize,
    > Default for Qcqp<T, N, NE, NI, NQ, R, W>
{
    fn default() -> Self {
        Self::new()
    }
}

/// The [`Qcqp`] type for the given scalar and sizes, with the workspace length filled in:
/// `qcqp_type!(f32; 80, 40, 0, 10, 2)` is
/// `Qcqp<f32, 80, 40, 0, 10, 2, { workspace_len(80, 40, 0, 10, 2) }>`.
#[macro_export]
macro_rules! qcqp_type {
    ($t:ty; $n:expr, $ne:expr, $ni:expr, $nq:expr, $r:expr) => {
        $crate::qcqp::Qcqp<$t, { $n }, { $ne }, { $ni }, { $nq }, { $r }, { $crate::qcqp::workspace_len($n, $ne, $ni, $nq, $r) }>
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three variables, one equality, one inequality, two quadratic constraints of rank 1.
    type Small = crate::qcqp_type!(f64; 3, 1, 1, 2, 1);

    fn unbounded(qp: &Small) -> bool {
        qp.lower.iter().all(|l| *l == f64::NEG_INFINITY)
            && qp.upper.iter().all(|u| *u == f64::INFINITY)
    }

    /// Every datum 1 (P = all ones), bounds [0, 1].
    fn filled() -> Small {
        let mut qp = Small::new();
        qp.p = [[1.0; 3]; 3];
        qp.q = [1.0; 3];
        qp.a = [[1.0; 3]];
        qp.b = [1.0];
        qp.g = [[1.0; 3]];
        qp.h = [1.0];
        qp.quad_l = [[[1.0; 3]]; 2];
        qp.quad_q = [[1.0; 3]; 2];
        qp.quad_r = [1.0; 2];
        qp.lower = [0.0; 3];
        qp.upper = [1.0; 3];
        qp
    }

    #[test]
    fn new_and_clear_leave_zero_data_and_no_bounds() {
        assert!(unbounded(&Small::new()));
        let mut qp = filled();
        qp.clear();
        assert!(unbounded(&qp));
        let zero = |v: &[f64]| v.iter().all(|e| *e == 0.0);
        assert!(zero(qp.p.as_flattened()) && zero(&qp.q));
        assert!(zero(qp.a.as_flattened()) && zero(&qp.b));
        assert!(zero(qp.g.as_flattened()) && zero(&qp.h));
        assert!(zero(qp.quad_l.as_flattened().as_flattened()));
        assert!(zero(qp.quad_q.as_flattened()) && zero(&qp.quad_r));
        // `clear_bounds` alone keeps the data.
        let mut qp = filled();
        qp.clear_bounds();
        assert!(unbounded(&qp));
        assert_eq!(
            (qp.q, qp.b, qp.h, qp.quad_r),
            ([1.0; 3], [1.0], [1.0], [1.0; 2])
        );
    }

    #[test]
    fn a_small_solve_and_its_multipliers_by_kind() {
        // min ½‖x‖² − x₀ − x₁ − 2x₂ s.t. x₀ + x₁ = 1, x₀ ≤ 0.3, x₁ ≤ 10, ½x₀² ≤ 1 (inactive),
        // ½x₂² ≤ ½ (active): x = (0.3, 0.7, 1); from x − (1, 1, 2) + y (1, 1, 0) + µ (1, 0, 0)
        // + λ₁ (0, 0, x₂) = 0: y = 0.3, µ = 0.4, λ₁ = 1.
        let mut qp = Small::new();
        qp.p = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        qp.q = [-1.0, -1.0, -2.0];
        qp.a = [[1.0, 1.0, 0.0]];
        qp.b = [1.0];
        qp.g = [[1.0, 0.0, 0.0]];
        qp.h = [0.3];
        qp.upper = [f64::INFINITY, 10.0, f64::INFINITY];
        qp.quad_l = [[[1.0, 0.0, 0.0]], [[0.0, 0.0, 1.0]]];
        qp.quad_r = [-1.0, -0.5];
        let info = qp.solve(&Settings::default(), Start::Cold).unwrap();
        assert_eq!(info.status, crate::qcqp::Status::Solved);
        // The polish lands on the active set's exact point; the interior point alone stops
        // at its tolerance, where a multiplier is still ~5e-7 from its limit.
        let tol = if cfg!(feature = "polish") { 1e-7 } else { 1e-6 };
        let near = |a: f64, b: f64| (a - b).abs() <= tol;
        let x = qp.x();
        assert!(
            near(x[0], 0.3) && near(x[1], 0.7) && near(x[2], 1.0),
            "{x:?}"
        );
        assert_eq!(qp.z().len(), Small::DIMS.m());
        let lengths = [
            qp.eq_multipliers().len(),
            qp.ineq_multipliers().len(),
            qp.upper_multipliers().len(),
            qp.lower_multipliers().len(),
        ];
        assert_eq!(lengths, [1, 1, 3, 3]);
        assert!(
            near(qp.eq_multipliers()[0], 0.3),
            "{:?}",
            qp.eq_multipliers()
        );
        assert!(
            near(qp.ineq_multipliers()[0], 0.4),
            "{:?}",
            qp.ineq_multipliers()
        );
        assert!(qp.upper_multipliers().iter().all(|z| near(*z, 0.0)));
        assert!(qp.lower_multipliers().iter().all(|z| near(*z, 0.0)));
        assert!(near(qp.quad_multiplier(0).unwrap(), 0.0));
        assert!(
            near(qp.quad_multiplier(1).unwrap(), 1.0),
            "{:?}",
            qp.quad_multiplier(1)
        );
        assert_eq!(qp.quad_multiplier(2), None);
        // A warm start is written where `solve` reads it.
        qp.x_mut().copy_from_slice(&[0.3, 0.7, 1.0]);
        qp.z_mut()[0] = 0.25;
        assert_eq!(qp.z()[0], 0.25);
        assert_eq!(qp.workspace().x(), &[0.3, 0.7, 1.0]);
        let info = qp
            .solve(&Settings::default(), Start::WarmPrimalDual)
            .unwrap();
        assert_eq!(info.status, crate::qcqp::Status::Solved);
        let x = qp.x();
        assert!(
            near(x[0], 0.3) && near(x[1], 0.7) && near(x[2], 1.0),
            "{x:?}"
        );
    }
}

//! The solver's workspace: one borrowed scalar buffer that the iteration carves up.

use super::dims::{Dims, N_VECTORS};
use super::status::DataError;

/// Borrowed workspace for run-time sizes: one buffer of at least [`Dims::workspace_len`]
/// scalars. [`crate::qcqp::Qcqp`] owns one with compile-time sizes.
///
/// After a solve the solution is read from here: [`Workspace::x`] (primal point) and
/// [`Workspace::z`] (conic duals, laid out as described in [`Dims`]); before a warm-started
/// solve, write the starting point into [`Workspace::x_mut`] (and [`Workspace::z_mut`]).
pub struct Workspace<'a, T> {
    pub(crate) dims: Dims,
    pub(crate) buf: &'a mut [T],
}

impl<'a, T> Workspace<'a, T> {
    /// A workspace in `buffer`, which must hold at least [`Dims::workspace_len`] scalars.
    pub fn from_buffer(dims: Dims, buffer: &'a mut [T]) -> Result<Self, DataError> {
        let expected = dims.workspace_len();
        match buffer.get_mut(..expected) {
            Some(buf) => Ok(Workspace { dims, buf }),
            None => Err(DataError::Length {
                field: "workspace buffer",
                expected,
            }),
        }
    }

    fn z_start(&self) -> usize {
        N_VECTORS * self.dims.n
    }
    /// The dimensions this workspace was made for.
    pub fn dims(&self) -> Dims {
        self.dims
    }
    /// Primal point (length `n`): the solution after a solve, the start of a warm start.
    pub fn x(&self) -> &[T] {
        &self.buf[..self.dims.n]
    }
    /// Mutable primal point, to set a warm start.
    pub fn x_mut(&mut self) -> &mut [T] {
        &mut self.buf[..self.dims.n]
    }
    /// Conic duals (length `m`, layout of [`Dims`]).
    pub fn z(&self) -> &[T] {
        let start = self.z_start();
        &self.buf[start..start + self.dims.m()]
    }
    /// Mutable conic duals, to set a warm start.
    pub fn z_mut(&mut self) -> &mut [T] {
        let start = self.z_start();
        let m = self.dims.m();
        &mut self.buf[start..start + m]
    }
    /// Conic slacks `s = b_c − A_c x` (length `m`) after a solve.
    pub fn s(&self) -> &[T] {
        let start = self.z_start() + self.dims.m();
        &self.buf[start..start + self.dims.m()]
    }
}

impl<T: nalgebra::RealField + Copy> Workspace<'_, T> {
    /// Multipliers of `A x = b` (sign convention: `P x + q + Aᵀy + Gᵀz_G + z_u − z_l + … = 0`).
    pub fn eq_multipliers(&self) -> &[T] {
        &self.z()[..self.dims.n_eq]
    }
    /// Multipliers (≥ 0) of `G x ≤ h`.
    pub fn ineq_multipliers(&self) -> &[T] {
        let d = self.dims;
        &self.z()[d.ineq_start()..d.upper_start()]
    }
    /// Multipliers (≥ 0) of `x ≤ upper` (0 where there is no bound).
    pub fn upper_multipliers(&self) -> &[T] {
        let d = self.dims;
        &self.z()[d.upper_start()..d.lower_start()]
    }
    /// Multipliers (≥ 0) of `lower ≤ x` (0 where there is no bound).
    pub fn lower_multipliers(&self) -> &[T] {
        let d = self.dims;
        &self.z()[d.lower_start()..d.soc_start()]
    }
    /// Multiplier `λ_i ≥ 0` of quadratic constraint `i` (`P x + q + λ_i (P_i x + q_i) + … = 0`),
    /// `None` if `i ≥ n_quad`. In the cone form it is `z_first − z_last` of cone `i`.
    pub fn quad_multiplier(&self, i: usize) -> Option<T> {
        let d = self.dims;
        if i >= d.n_quad {
            return None;
        }
        let row = d.soc_start() + i * d.soc_dim();
        let z = self.z();
        Some(z[row] - z[row + d.soc_dim() - 1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::qcqp::{solve, ProblemRef, Settings, Start, Status};

    /// What a solve leaves in a borrowed workspace, read through its accessors: the problem of
    /// `qcqp::fixed`'s multiplier test, `min ½‖x‖² − x₀ − x₁ − 2x₂` s.t. `x₀ + x₁ = 1`,
    /// `x₀ ≤ 0.3`, `x₁ ≤ 10`, `½x₀² ≤ 1` (inactive), `½x₂² ≤ ½` (active), whose solution
    /// `x = (0.3, 0.7, 1)` has `y = 0.3`, `µ = 0.4`, `λ = (0, 1)` and the slacks `0` on the active
    /// row and `9.3` on `x₁`'s bound.
    #[test]
    fn the_accessors_read_the_solution_of_a_solve() {
        let dims = Dims {
            n: 3,
            n_eq: 1,
            n_ineq: 1,
            n_quad: 2,
            rank: 1,
        };
        let mut p = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        let inf = f64::INFINITY;
        let mut problem = ProblemRef {
            dims,
            p: &mut p,
            q: &[-1.0, -1.0, -2.0],
            a: &[1.0, 1.0, 0.0],
            b: &[1.0],
            g: &[1.0, 0.0, 0.0],
            h: &[0.3],
            lower: &[-inf; 3],
            upper: &[inf, 10.0, inf],
            quad_l: &[1.0, 0.0, 0.0, 0.0, 0.0, 1.0],
            quad_q: &[0.0; 6],
            quad_r: &[-1.0, -0.5],
        };
        let mut buffer = [0.0; 1024];
        let mut ws = Workspace::from_buffer(dims, &mut buffer).unwrap();
        let info = solve(&mut problem, &mut ws, &Settings::default(), Start::Cold).unwrap();
        assert_eq!(info.status, Status::Solved);
        // The polish lands on the active set's exact point; the interior point alone stops
        // at its tolerance, where a multiplier is still ~5e-7 from its limit.
        let tol = if cfg!(feature = "polish") { 1e-7 } else { 1e-6 };
        let near = |a: f64, b: f64| (a - b).abs() <= tol;
        assert_eq!(ws.dims(), dims);
        let x = ws.x();
        assert!(
            near(x[0], 0.3) && near(x[1], 0.7) && near(x[2], 1.0),
            "{x:?}"
        );
        let (m, upper) = (dims.m(), dims.upper_start());
        assert_eq!((ws.z().len(), ws.s().len()), (m, m));
        let s = ws.s();
        assert!(
            near(s[dims.ineq_start()], 0.0) && near(s[upper + 1], 9.3),
            "{s:?}"
        );
        assert!(near(ws.eq_multipliers()[0], 0.3));
        assert!(near(ws.ineq_multipliers()[0], 0.4));
        assert!(ws.upper_multipliers().iter().all(|z| near(*z, 0.0)));
        assert!(ws.lower_multipliers().iter().all(|z| near(*z, 0.0)));
        let lambda = [ws.quad_multiplier(0), ws.quad_multiplier(1)];
        assert!(
            near(lambda[0].unwrap(), 0.0) && near(lambda[1].unwrap(), 1.0),
            "{lambda:?}"
        );
        assert_eq!(ws.quad_multiplier(2), None);
    }
}

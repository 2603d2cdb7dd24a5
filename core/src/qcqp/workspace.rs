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

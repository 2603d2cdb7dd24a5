//! The parts of the condensed QCQP that depend on the initial state: the linear cost `q`, the
//! constant, and the offsets `σ_i` of the predicted states.
//!
//! A cost block adds `scale · ‖Lᵀ (C_x δx_i + C_v δv_i + c)‖²` with `δx_i = S_i δV + σ_i`. With
//! `g = Lᵀ (C_x σ_i + c)` its linear term is `2·scale·(S_iᵀ C_xᵀ L g + E_iᵀ C_vᵀ L g)`. Summed
//! over the horizon, `Σ_i S_iᵀ h_i` is one backward (adjoint) recursion
//! `λ_NP = h_NP`, `λ_i = A_iᵀ λ_{i+1} + h_i`, input block `j` getting `B_jᵀ λ_{j+1}`: `O(N_p)`
//! work, where forming it through `S_i` would be `O(N_p²)` and need every `S_i`.

use super::super::stage::CostBlock;
use crate::real::{lit, Real};
use nalgebra::{SMatrix, SVector};

/// What one cost block adds to `q` and to the constant, split by where it enters `z`.
pub(super) struct BlockGradient<T, const NX: usize, const NV: usize> {
    /// `h`: the block adds `S_iᵀ h` to `q`.
    pub state: SVector<T, NX>,
    /// Added to the stage's own input block of `q`.
    pub input: SVector<T, NV>,
    /// Added to the cost constant.
    pub constant: T,
}

/// `Lᵀ v` (`L` lower triangular).
fn scaled<T: Real, const R: usize>(factor: &SMatrix<T, R, R>, v: &SVector<T, R>) -> SVector<T, R> {
    let mut out = SVector::<T, R>::zeros();
    for r in 0..R {
        let mut s = lit::<T>(0.0);
        for k in r..R {
            s += factor[(k, r)] * v[k];
        }
        out[r] = s;
    }
    out
}

/// `L v`.
fn unscaled<T: Real, const R: usize>(
    factor: &SMatrix<T, R, R>,
    v: &SVector<T, R>,
) -> SVector<T, R> {
    let mut out = SVector::<T, R>::zeros();
    for r in 0..R {
        let mut s = lit::<T>(0.0);
        for k in 0..=r {
            s += factor[(r, k)] * v[k];
        }
        out[r] = s;
    }
    out
}

/// The linear and constant terms of `scale ·` the block's square (its Hessian is
/// [`super::kernels::add_block_hessian`]'s) at state offset `offset = σ_i`. With the cross
/// term dropped (the paper's (32)) the input part is `‖Lᵀ C_v δv‖² + 2 cᵀ W C_v δv`.
pub(super) fn block_gradient<T: Real, const R: usize, const NX: usize, const NV: usize>(
    block: &CostBlock<T, R, NX, NV>,
    offset: &SVector<T, NX>,
    scale: T,
) -> BlockGradient<T, NX, NV> {
    let two = lit::<T>(2.0) * scale;
    let factor = &block.weight_factor;
    let mut residual = block.value;
    residual.gemv(lit(1.0), &block.dx, offset, lit(1.0));
    let g = scaled(factor, &residual);
    let weighted = unscaled(factor, &g);
    let mut state = SVector::<T, NX>::zeros();
    state.gemv_tr(two, &block.dx, &weighted, lit(0.0));
    let input_weighted = if block.drop_cross_term {
        unscaled(factor, &scaled(factor, &block.value))
    } else {
        weighted
    };
    let mut input = SVector::<T, NV>::zeros();
    input.gemv_tr(two, &block.dv, &input_weighted, lit(0.0));
    BlockGradient {
        state,
        input,
        constant: scale * g.norm_squared(),
    }
}

/// One step of the adjoint recursion: the input block `B_iᵀ λ_{i+1}` and `λ_i = A_iᵀ λ_{i+1} + h_i`
/// (in place), for a stage with explicit Euler's position rows (`[I, Δt I]` in `A`, zeros in
/// `B`; [`super::Stage`]). Each entry is the dot product of a whole column of `A` or `B`
/// (rebuilt with its position rows) with `λ_{i+1}`: the same sums in the same order as with
/// the stored full matrices, so the gradient is unchanged bit for bit.
pub(super) fn adjoint_step<T: Real, const NQ: usize, const NX: usize, const NV: usize>(
    dt: T,
    a_velocity: &SMatrix<T, NQ, NX>,
    b_velocity: &SMatrix<T, NQ, NV>,
    h: &SVector<T, NX>,
    adjoint: &mut SVector<T, NX>,
) -> SVector<T, NV> {
    let input = SVector::<T, NV>::from_fn(|c, _| {
        let column = SVector::<T, NX>::from_fn(|r, _| {
            if r < NQ {
                lit(0.0)
            } else {
                b_velocity[(r - NQ, c)]
            }
        });
        column.dot(adjoint)
    });
    let next = SVector::<T, NX>::from_fn(|k, _| {
        let column = SVector::<T, NX>::from_fn(|r, _| {
            if r >= NQ {
                a_velocity[(r - NQ, k)]
            } else if k == r {
                lit(1.0)
            } else if k == NQ + r {
                dt
            } else {
                lit(0.0)
            }
        });
        column.dot(adjoint) + h[k]
    });
    *adjoint = next;
    input
}

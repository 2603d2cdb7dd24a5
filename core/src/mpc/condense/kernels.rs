//! Kernels of the condenser that exploit the structure of the prediction.
//!
//! The state sensitivity `S_i = ∂δx_i/∂δV` of state `i` is lower block-triangular: only its
//! first `i·NV` columns (the inputs before state `i`) can be non-zero. Every product with it
//! runs over those columns only, and each cost block adds to the leading
//! `(i+1)·NV × (i+1)·NV` block of `P`, lower triangle only (mirrored once at the end). This
//! cuts the condensing work by about 3× at `N_p = 10` against full `NZ`-wide products.

use super::super::stage::CostBlock;
use super::packed::LowerColumns;
use crate::real::{lit, Real};
use nalgebra::{SMatrix, SVector};

/// `rows[:, c] = Lᵀ rows[:, c]` for `c` in `from..to` (`L` lower triangular, so `Lᵀ` upper).
fn scale_columns<T: Real, const R: usize, const NZ: usize>(
    factor: &SMatrix<T, R, R>,
    rows: &mut SMatrix<T, R, NZ>,
    from: usize,
    to: usize,
) {
    // A diagonal factor (the paper's identity task weights, `W_c = w I`) scales each row, and
    // the identity leaves it alone: the same numbers as the full product, whose other terms
    // are exact zeros.
    let diagonal = (0..R).all(|r| (r + 1..R).all(|k| factor[(k, r)] == lit(0.0)));
    if diagonal {
        if (0..R).all(|r| factor[(r, r)] == lit(1.0)) {
            return;
        }
        for c in from..to.min(NZ) {
            for r in 0..R {
                rows[(r, c)] = factor[(r, r)] * rows[(r, c)];
            }
        }
        return;
    }
    for c in from..to.min(NZ) {
        let mut column = SVector::<T, R>::zeros();
        for r in 0..R {
            let mut v = lit::<T>(0.0);
            for k in r..R {
                v += factor[(k, r)] * rows[(k, c)];
            }
            column[r] = v;
        }
        for r in 0..R {
            rows[(r, c)] = column[r];
        }
    }
}

/// `P[a, b] += f · rows[:, a] · rows[:, b]` for `from ≤ b ≤ a < to` (lower triangle).
fn add_gram<T: Real, const R: usize, const NZ: usize>(
    p: &mut impl LowerColumns<T>,
    rows: &SMatrix<T, R, NZ>,
    from: usize,
    to: usize,
    f: T,
) {
    let to = to.min(NZ);
    for b in from..to {
        for (entry, a) in p.lower_column_mut(b).iter_mut().zip(b..to) {
            let mut v = lit::<T>(0.0);
            for r in 0..R {
                v += rows[(r, a)] * rows[(r, b)];
            }
            *entry += f * v;
        }
    }
}

/// [`add_gram`] of `first` then of `second` in one sweep over `P`: each entry gets the same
/// two additions in the same order as two calls would make, so the result is identical,
/// at one pass over the triangle instead of two.
fn add_gram_pair<T: Real, const RA: usize, const RB: usize, const NZ: usize>(
    p: &mut impl LowerColumns<T>,
    first: &SMatrix<T, RA, NZ>,
    second: &SMatrix<T, RB, NZ>,
    to: usize,
    f: T,
) {
    let to = to.min(NZ);
    for b in 0..to {
        for (entry, a) in p.lower_column_mut(b).iter_mut().zip(b..to) {
            let mut va = lit::<T>(0.0);
            for r in 0..RA {
                va += first[(r, a)] * first[(r, b)];
            }
            let mut vb = lit::<T>(0.0);
            for r in 0..RB {
                vb += second[(r, a)] * second[(r, b)];
            }
            *entry = (*entry + f * va) + f * vb;
        }
    }
}

/// Where a cost block's residual depends on `z`: the first `state_columns` columns through
/// the state, and `NV` columns from `input_column` through the stage's own input (if any).
#[derive(Clone, Copy)]
pub(super) struct BlockColumns {
    /// Columns `0..state_columns` of the state sensitivity that may be non-zero.
    pub state_columns: usize,
    /// First column of the stage's input, at or after `state_columns`.
    pub input_column: Option<usize>,
}

/// Adds the Hessian of `scale · ‖Lᵀ (C_x (S z + σ) + C_v δv + c)‖²` (or, with the cross term
/// dropped, of `scale · (‖Lᵀ(C_x δx + c)‖² + ‖Lᵀ C_v δv‖²)`) to `½ zᵀ P z`, lower triangle of
/// `P` only. `rows` is scratch. The linear and constant terms are [`super::gradient`]'s.
pub(super) fn add_block_hessian<
    T: Real,
    const R: usize,
    const NX: usize,
    const NV: usize,
    const NZ: usize,
>(
    block: &CostBlock<T, R, NX, NV>,
    sens: &SMatrix<T, NX, NZ>,
    columns: BlockColumns,
    rows: &mut SMatrix<T, R, NZ>,
    p: &mut impl LowerColumns<T>,
    scale: T,
) {
    let two = lit::<T>(2.0) * scale;
    let factor = &block.weight_factor;
    let states = columns.state_columns.min(NZ);
    match columns.input_column {
        Some(first) if !block.drop_cross_term => {
            contiguous_rows(block, sens, states, first, rows);
            add_gram(p, rows, 0, first + NV, two);
        }
        input => {
            // The state part; with the cross term dropped, the input part on its own after it.
            state_rows(block, sens, states, rows);
            scale_columns(factor, rows, 0, states);
            add_gram(p, rows, 0, states, two);
            if let Some(first) = input {
                input_rows(block, first, rows);
                scale_columns(factor, rows, first, first + NV);
                add_gram(p, rows, first, first + NV, two);
            }
        }
    }
}

/// `rows[:, first..first + NV] = C_v` (columns past `NZ` are skipped).
fn input_rows<T: Real, const R: usize, const NX: usize, const NV: usize, const NZ: usize>(
    block: &CostBlock<T, R, NX, NV>,
    first: usize,
    rows: &mut SMatrix<T, R, NZ>,
) {
    for c in 0..NV {
        for r in 0..R {
            if let Some(v) = rows.get_mut((r, first + c)) {
                *v = block.dv[(r, c)];
            }
        }
    }
}

/// `rows = C_x S` on the state columns `0..states`.
fn state_rows<T: Real, const R: usize, const NX: usize, const NV: usize, const NZ: usize>(
    block: &CostBlock<T, R, NX, NV>,
    sens: &SMatrix<T, NX, NZ>,
    states: usize,
    rows: &mut SMatrix<T, R, NZ>,
) {
    left_mul_columns(&block.dx, sens, states, rows.as_mut_slice());
}

/// `out[:, c] = M S[..K, c]` for the columns `c < columns` (the first `K ≤ NX` rows of `S`:
/// all of them for a cost block's `C_x`, the positions for a task Jacobian) of `out`,
/// column-major with `R` rows (an `R × NZ` matrix's slice, or a packed block of
/// [`super::packed::StateRows`]). Column by column with the rows of `M` innermost, so it
/// vectorises; each entry sums over `k` in order from 0.
pub(super) fn left_mul_columns<
    T: Real,
    const R: usize,
    const K: usize,
    const NX: usize,
    const NZ: usize,
>(
    m: &SMatrix<T, R, K>,
    sens: &SMatrix<T, NX, NZ>,
    columns: usize,
    out: &mut [T],
) {
    for (c, column) in out.chunks_exact_mut(R).take(columns.min(NZ)).enumerate() {
        column.fill(lit(0.0));
        for k in 0..K.min(NX) {
            let s = sens[(k, c)];
            for (r, v) in column.iter_mut().enumerate() {
                *v += m[(r, k)] * s;
            }
        }
    }
}

/// `rows = Lᵀ [C_x S, 0, C_v]` on columns `0..first + NV`: state and input columns as one
/// contiguous range (zeros between them), the exact square's rows.
fn contiguous_rows<T: Real, const R: usize, const NX: usize, const NV: usize, const NZ: usize>(
    block: &CostBlock<T, R, NX, NV>,
    sens: &SMatrix<T, NX, NZ>,
    states: usize,
    first: usize,
    rows: &mut SMatrix<T, R, NZ>,
) {
    state_rows(block, sens, states, rows);
    finish_contiguous_rows(block, states, first, rows);
}

/// The rest of [`contiguous_rows`] once `rows = C_x S` holds on the state columns.
fn finish_contiguous_rows<
    T: Real,
    const R: usize,
    const NX: usize,
    const NV: usize,
    const NZ: usize,
>(
    block: &CostBlock<T, R, NX, NV>,
    states: usize,
    first: usize,
    rows: &mut SMatrix<T, R, NZ>,
) {
    for c in states..first.min(NZ) {
        for r in 0..R {
            rows[(r, c)] = lit(0.0);
        }
    }
    input_rows(block, first, rows);
    scale_columns(&block.weight_factor, rows, 0, first + NV);
}

/// [`state_rows`] of two blocks in one pass over `S` (each entry summed as on its own).
fn state_rows_pair<
    T: Real,
    const RA: usize,
    const RB: usize,
    const NX: usize,
    const NV: usize,
    const NZ: usize,
>(
    a: &CostBlock<T, RA, NX, NV>,
    b: &CostBlock<T, RB, NX, NV>,
    sens: &SMatrix<T, NX, NZ>,
    states: usize,
    rows_a: &mut SMatrix<T, RA, NZ>,
    rows_b: &mut SMatrix<T, RB, NZ>,
) {
    for c in 0..states.min(NZ) {
        for r in 0..RA {
            rows_a[(r, c)] = lit(0.0);
        }
        for r in 0..RB {
            rows_b[(r, c)] = lit(0.0);
        }
        for k in 0..NX {
            let s = sens[(k, c)];
            for r in 0..RA {
                rows_a[(r, c)] += a.dx[(r, k)] * s;
            }
            for r in 0..RB {
                rows_b[(r, c)] += b.dx[(r, k)] * s;
            }
        }
    }
}

/// [`add_block_hessian`] of `first` then of `second` (same columns, scale 1): the same result,
/// bit for bit, with their Gram products in one sweep over `P` when both are exact squares
/// with an input (the stage's task and force blocks).
pub(super) fn add_block_hessian_pair<
    T: Real,
    const RA: usize,
    const RB: usize,
    const NX: usize,
    const NV: usize,
    const NZ: usize,
>(
    first: (&CostBlock<T, RA, NX, NV>, &mut SMatrix<T, RA, NZ>),
    second: (&CostBlock<T, RB, NX, NV>, &mut SMatrix<T, RB, NZ>),
    sens: &SMatrix<T, NX, NZ>,
    columns: BlockColumns,
    p: &mut impl LowerColumns<T>,
) {
    let ((a, rows_a), (b, rows_b)) = (first, second);
    let one = lit::<T>(1.0);
    let input = match columns.input_column {
        Some(input) if !a.drop_cross_term && !b.drop_cross_term => input,
        _ => {
            add_block_hessian(a, sens, columns, rows_a, p, one);
            add_block_hessian(b, sens, columns, rows_b, p, one);
            return;
        }
    };
    let states = columns.state_columns.min(NZ);
    state_rows_pair(a, b, sens, states, rows_a, rows_b);
    finish_contiguous_rows(a, states, input, rows_a);
    finish_contiguous_rows(b, states, input, rows_b);
    add_gram_pair(p, rows_a, rows_b, input + NV, lit(2.0));
}

/// `S ← A S + B E_i` in place, on the columns that can be non-zero: `S_i` lives in columns
/// `0..state_columns` (zero past them), `B` enters at `input_column`. For a stage with explicit
/// Euler's position rows (`[I, Δt I]` in `A`, zeros in `B`; [`super::Stage`]): the position
/// rows take two products each, the velocity rows `A_v S` (into an `NQ`-vector first, since
/// they read the whole old column).
pub(super) fn propagate_sensitivity<
    T: Real,
    const NQ: usize,
    const NX: usize,
    const NV: usize,
    const NZ: usize,
>(
    dt: T,
    a_velocity: &SMatrix<T, NQ, NX>,
    b_velocity: &SMatrix<T, NQ, NV>,
    sens: &mut SMatrix<T, NX, NZ>,
    state_columns: usize,
    input_column: usize,
) {
    for c in 0..state_columns.min(NZ) {
        // The velocity rows from the whole old column, then the position rows (which read
        // only their own entry and the old velocity), then the velocity rows written back.
        let mut velocity = SVector::<T, NQ>::zeros();
        for k in 0..NX {
            let s = sens[(k, c)];
            for r in 0..NQ {
                velocity[r] += a_velocity[(r, k)] * s;
            }
        }
        for r in 0..NQ {
            sens[(r, c)] = (lit::<T>(0.0) + sens[(r, c)]) + dt * sens[(r + NQ, c)];
            sens[(NQ + r, c)] = velocity[r];
        }
    }
    for c in state_columns.min(NZ)..input_column.min(NZ) {
        for r in 0..NX {
            sens[(r, c)] = lit(0.0);
        }
    }
    for c in 0..NV {
        for r in 0..NX {
            if let Some(v) = sens.get_mut((r, input_column + c)) {
                *v = if r < NQ {
                    lit(0.0)
                } else {
                    b_velocity[(r - NQ, c)]
                };
            }
        }
    }
}

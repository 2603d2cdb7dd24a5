//! The condenser's buffers, and what it keeps from one re-plan to the next.
//!
//! The matrices of the condensed QCQP (the stage part of `P`, the hierarchy rows `J S^q`, the
//! equality and velocity-limit rows) depend only on the stages, not on the initial state. A
//! re-plan `s` samples later keeps the last `N_p − s` stages of the previous one as its first
//! ones, so these matrices are the previous ones moved up and left by `s` stages: state `i` of the new plan is state `i + s` of
//! the old one, and the inputs that dropped out were its first `s·NV` columns. Only the `s`
//! new stages are condensed. The result is the same, bit for bit, as condensing every stage:
//! each kept entry is the same sum of the same products in the same order.

use super::packed::{PackedLower, StateRows};
use crate::real::{fill, lit, Real};
use nalgebra::{SMatrix, SVector};

/// Buffers of the condenser and the cache of the last horizon's matrices (caller-owned: no
/// large stack temporaries).
///
/// Const parameters as [`super::condense`]'s; `NP` stages, `NEQ` equality and `NG` general rows,
/// `NZP` and `NGR` the lengths of the packed stage Hessian and hierarchy rows
/// ([`crate::mpc::layout::packed_triangle`], [`crate::mpc::layout::state_rows_len`]).
#[derive(Clone, Debug, PartialEq)]
pub struct CondenseWorkspace<
    T,
    const NX: usize,
    const NZ: usize,
    const NT: usize,
    const NC: usize,
    const NP: usize,
    const NEQ: usize,
    const NG: usize,
    const NV: usize,
    const NZP: usize,
    const NGR: usize,
> {
    /// Sensitivity `S_i` of the stage being condensed (`S_NP` after a condense), updated in
    /// place by each stage (`S_{i+1}` needs only `S_i`'s column being rewritten, one NX-vector
    /// of temporary, not a second NX × NZ matrix).
    pub(super) sens: SMatrix<T, NX, NZ>,
    /// Offsets `σ_0 … σ_{NP−1}` of the last condense.
    pub(super) offsets: [SVector<T, NX>; NP],
    /// `σ_NP`.
    pub(super) offset: SVector<T, NX>,
    pub(super) task_rows: SMatrix<T, NT, NZ>,
    pub(super) force_rows: SMatrix<T, NC, NZ>,
    /// Σ over the stages of their cost blocks' Hessians (no terminal cost, regularisation or
    /// slack), its lower triangle packed.
    pub(super) stage_hessian: PackedLower<T, NZ, NZP>,
    /// `J_i S_i^q` of states `1 … NP`, the columns of the inputs before each state.
    pub(super) hierarchy_rows: StateRows<T, NT, NV, NP, NGR>,
    /// The `z` part of the equality rows (`Aᵀ`).
    pub(super) equality_rows: SMatrix<T, NZ, NEQ>,
    /// The `z` part of the velocity-limit rows (`Gᵀ`).
    pub(super) velocity_rows: SMatrix<T, NZ, NG>,
    /// The cached matrices belong to the horizon of the last condense, which succeeded.
    pub(super) valid: bool,
    /// That horizon's ring position of stage 0 ([`super::Horizon`]).
    pub(super) ring_first: usize,
}

impl<
        T: Real,
        const NX: usize,
        const NZ: usize,
        const NT: usize,
        const NC: usize,
        const NP: usize,
        const NEQ: usize,
        const NG: usize,
        const NV: usize,
        const NZP: usize,
        const NGR: usize,
    > CondenseWorkspace<T, NX, NZ, NT, NC, NP, NEQ, NG, NV, NZP, NGR>
{
    /// Zeroed buffers, nothing cached.
    pub fn new() -> Self {
        Self {
            sens: SMatrix::zeros(),
            offsets: [SVector::zeros(); NP],
            offset: SVector::zeros(),
            task_rows: SMatrix::zeros(),
            force_rows: SMatrix::zeros(),
            stage_hessian: PackedLower::zeros(),
            hierarchy_rows: StateRows::zeros(),
            equality_rows: SMatrix::zeros(),
            velocity_rows: SMatrix::zeros(),
            valid: false,
            ring_first: 0,
        }
    }

    /// Predicted state deviation after the last `condense` for input `z`: only valid for the
    /// terminal state (the workspace keeps the last sensitivity).
    pub fn terminal_state(&self, z: &SVector<T, NZ>) -> SVector<T, NX> {
        let mut x = self.offset;
        x.gemv(lit(1.0), &self.sens, z, lit(1.0));
        x
    }

    /// Prepares the cache for a horizon that is the last one advanced by `shifted` stages
    /// (`None`: unrelated or no valid cache; `valid` is the caller's, [`super::condense`]'s,
    /// to keep) and returns how many leading stages it still covers; their
    /// matrices need no work. `S` is then `S_kept`. `ring_first`: the new horizon's ring
    /// position of stage 0 (a shift the ring does not show condenses everything). `ne`, `nq`:
    /// equality rows per stage, velocity rows per state (halved).
    pub(super) fn keep_shifted(
        &mut self,
        shifted: Option<usize>,
        ring_first: usize,
        ne: usize,
        nq: usize,
    ) -> usize {
        let kept = match shifted {
            Some(s) if s < NP && (self.ring_first + s) % NP == ring_first => NP - s,
            _ => 0,
        };
        let s = NP - kept;
        if kept == 0 {
            fill(&mut self.sens, lit(0.0));
            self.stage_hessian.clear();
            self.hierarchy_rows.clear();
            fill(&mut self.equality_rows, lit(0.0));
            fill(&mut self.velocity_rows, lit(0.0));
        } else if s > 0 {
            let d = s * NV;
            self.stage_hessian.shift_up_left(d);
            shift_up_left(self.sens.as_mut_slice(), NX, 0, d);
            self.hierarchy_rows.shift(s);
            shift_up_left(self.equality_rows.as_mut_slice(), NZ, d, s * ne);
            shift_up_left(self.velocity_rows.as_mut_slice(), NZ, d, 2 * s * nq);
        }
        // `S` is zero past the columns of the kept stages' inputs (the shift fills the columns
        // it vacates with zeros), which `propagate_sensitivity` relies on.
        kept
    }
}

impl<
        T: Real,
        const NX: usize,
        const NZ: usize,
        const NT: usize,
        const NC: usize,
        const NP: usize,
        const NEQ: usize,
        const NG: usize,
        const NV: usize,
        const NZP: usize,
        const NGR: usize,
    > Default for CondenseWorkspace<T, NX, NZ, NT, NC, NP, NEQ, NG, NV, NZP, NGR>
{
    fn default() -> Self {
        Self::new()
    }
}

/// `M[r, c] = M[r + dr, c + dc]` (zero where that is outside `M`) for the column-major
/// `rows × (len / rows)` matrix in `data`. In place: each entry reads one at a higher index.
fn shift_up_left<T: Real>(data: &mut [T], rows: usize, dr: usize, dc: usize) {
    if rows == 0 {
        return;
    }
    let columns = data.len() / rows;
    let (kept_rows, kept_columns) = (rows.saturating_sub(dr), columns.saturating_sub(dc));
    for c in 0..columns {
        let to = c * rows;
        if c < kept_columns && kept_rows > 0 {
            let from = (c + dc) * rows + dr;
            data.copy_within(from..from + kept_rows, to);
            fill_slice(data.get_mut(to + kept_rows..to + rows));
        } else {
            fill_slice(data.get_mut(to..to + rows));
        }
    }
}

fn fill_slice<T: Real>(part: Option<&mut [T]>) {
    if let Some(part) = part {
        part.fill(lit(0.0));
    }
}

//! The two matrices the condenser caches between re-plans, stored without the zeros their
//! full forms hold (on a microcontroller that is static RAM):
//!
//! - the stage Hessian, symmetric: only its lower triangle, column by column
//!   ([`PackedLower`], `N (N + 1) / 2` entries instead of `N²`);
//! - the hierarchy rows `G_i = J_i S_i^q` of states `1 … N_p`: `S_i` depends on the inputs
//!   before state `i` only, so `G_i` has `i·NV` columns that can be non-zero ([`StateRows`],
//!   `NT·NV·N_p (N_p + 1) / 2` entries instead of `N_p·NT·NZ`).
//!
//! Their lengths are const parameters (`NZP`, `NGR`) because stable Rust cannot compute an
//! array length from other const parameters; [`crate::mpc::layout`] derives them once.

use crate::real::{lit, Real};
use nalgebra::SMatrix;

/// A square matrix whose lower triangle the condenser's kernels accumulate, a column at a time.
pub(super) trait LowerColumns<T> {
    /// Entries `(c, c), (c + 1, c), …, (N − 1, c)` of column `c`, in order (empty past `N`).
    fn lower_column_mut(&mut self, c: usize) -> &mut [T];
}

impl<T: Real, const N: usize> LowerColumns<T> for SMatrix<T, N, N> {
    fn lower_column_mut(&mut self, c: usize) -> &mut [T] {
        // Column-major: column `c` is `c N .. (c + 1) N`, its diagonal entry `c N + c`.
        self.as_mut_slice()
            .get_mut(c * N + c..(c + 1) * N)
            .unwrap_or_default()
    }
}

/// Start of column `c` in the packed lower triangle of an `n × n` matrix: the columns before
/// it hold `n, n − 1, …, n − c + 1` entries.
const fn column_start(n: usize, c: usize) -> usize {
    c * n - c * c.saturating_sub(1) / 2
}

/// The lower triangle of a symmetric `N × N` matrix, column by column (`LEN = N (N + 1) / 2`,
/// [`crate::mpc::layout::packed_triangle`]).
#[derive(Clone, Debug, PartialEq)]
pub struct PackedLower<T, const N: usize, const LEN: usize> {
    data: [T; LEN],
}

impl<T: Real, const N: usize, const LEN: usize> PackedLower<T, N, LEN> {
    /// All zeros.
    pub fn zeros() -> Self {
        const { assert!(LEN == N * (N + 1) / 2, "LEN must be N (N + 1) / 2") };
        Self {
            data: [lit(0.0); LEN],
        }
    }

    /// Entry `(r, c)` of the symmetric matrix (either triangle; zero out of range).
    pub fn get(&self, r: usize, c: usize) -> T {
        let (r, c) = if r >= c { (r, c) } else { (c, r) };
        if r >= N {
            return lit(0.0);
        }
        self.data
            .get(column_start(N, c) + r - c)
            .copied()
            .unwrap_or(lit(0.0))
    }

    /// Sets every entry to zero.
    pub(super) fn clear(&mut self) {
        self.data.fill(lit(0.0));
    }

    /// `M[r, c] = M[r + d, c + d]`, zero where that is outside `M`: the matrix of a horizon
    /// moved up and left by `d` variables. In place, column by column: column `c` is written
    /// below the start of column `c + 1`, and every later column reads from beyond that.
    pub(super) fn shift_up_left(&mut self, d: usize) {
        for c in 0..N {
            let to = column_start(N, c);
            let len = N - c;
            let kept = if c + d < N { N - c - d } else { 0 };
            if kept > 0 {
                let from = column_start(N, c + d);
                self.data.copy_within(from..from + kept, to);
            }
            if let Some(rest) = self.data.get_mut(to + kept..to + len) {
                rest.fill(lit(0.0));
            }
        }
    }

    /// Writes the matrix into `full`'s lower triangle and zeros into its strict upper one.
    pub(super) fn unpack_lower(&self, full: &mut SMatrix<T, N, N>) {
        for c in 0..N {
            for r in 0..c {
                full[(r, c)] = lit(0.0);
            }
            let start = column_start(N, c);
            for r in c..N {
                full[(r, c)] = self.data.get(start + r - c).copied().unwrap_or(lit(0.0));
            }
        }
    }
}

impl<T: Real, const N: usize, const LEN: usize> LowerColumns<T> for PackedLower<T, N, LEN> {
    fn lower_column_mut(&mut self, c: usize) -> &mut [T] {
        let start = column_start(N, c.min(N));
        self.data
            .get_mut(start..start + N.saturating_sub(c))
            .unwrap_or_default()
    }
}

/// Start of state `i`'s block (index `i`, state `i + 1`) when block `j` holds `NT·NV·(j + 1)`
/// entries.
const fn block_start(rows: usize, nv: usize, i: usize) -> usize {
    rows * nv * (i * (i + 1) / 2)
}

/// `G_i = J_i S_i^q` of states `1 … NP`, each `NT × i·NV` column-major (its columns past `i·NV`
/// are zero and not stored): `LEN = NT·NV·NP (NP + 1) / 2`
/// ([`crate::mpc::layout::state_rows_len`]).
#[derive(Clone, Debug, PartialEq)]
pub struct StateRows<T, const NT: usize, const NV: usize, const NP: usize, const LEN: usize> {
    data: [T; LEN],
}

impl<T: Real, const NT: usize, const NV: usize, const NP: usize, const LEN: usize>
    StateRows<T, NT, NV, NP, LEN>
{
    /// All zeros.
    pub fn zeros() -> Self {
        const {
            assert!(
                LEN == NT * NV * (NP * (NP + 1) / 2),
                "LEN must be NT NV NP (NP + 1) / 2"
            )
        };
        Self {
            data: [lit(0.0); LEN],
        }
    }

    /// Where the rows of state `state` lie in the data (empty for `state` 0 or past `NP`).
    fn block(state: usize) -> core::ops::Range<usize> {
        match state.checked_sub(1).filter(|&i| i < NP) {
            Some(i) => block_start(NT, NV, i)..block_start(NT, NV, i + 1),
            None => 0..0,
        }
    }

    /// The rows of state `state` (`1 …= NP`): `NT × state·NV`, column-major; empty for
    /// `state` 0 or past `NP`.
    pub fn state(&self, state: usize) -> &[T] {
        self.data.get(Self::block(state)).unwrap_or_default()
    }

    /// [`Self::state`], mutable.
    pub(super) fn state_mut(&mut self, state: usize) -> &mut [T] {
        self.data.get_mut(Self::block(state)).unwrap_or_default()
    }

    /// Sets every entry to zero.
    pub(super) fn clear(&mut self) {
        self.data.fill(lit(0.0));
    }

    /// The rows of a horizon advanced by `s` stages: state `i` gets state `i + s`'s rows
    /// without their first `s·NV` columns (the inputs that dropped out), which leaves exactly
    /// `i·NV`; the last `s` states are zeroed. In place, in increasing order: each block is
    /// written below the next one's start, and later blocks read from beyond that.
    pub(super) fn shift(&mut self, s: usize) {
        for i in 0..NP {
            let to = block_start(NT, NV, i);
            let len = block_start(NT, NV, i + 1) - to;
            if i + s < NP {
                let from = block_start(NT, NV, i + s) + NT * NV * s;
                self.data.copy_within(from..from + len, to);
            } else if let Some(block) = self.data.get_mut(to..to + len) {
                block.fill(lit(0.0));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A symmetric 5 × 5 matrix with distinct entries.
    fn symmetric() -> SMatrix<f64, 5, 5> {
        SMatrix::from_fn(|r, c| {
            let (a, b) = (r.max(c), r.min(c));
            (10 * a + b) as f64 + 1.0
        })
    }

    fn packed(m: &SMatrix<f64, 5, 5>) -> PackedLower<f64, 5, 15> {
        let mut p = PackedLower::zeros();
        for c in 0..5 {
            for (k, v) in p.lower_column_mut(c).iter_mut().enumerate() {
                *v = m[(c + k, c)];
            }
        }
        p
    }

    #[test]
    fn a_packed_column_is_the_full_columns_lower_part() {
        let m = symmetric();
        let p = packed(&m);
        for r in 0..5 {
            for c in 0..5 {
                assert_eq!(p.get(r, c), m[(r, c)], "({r}, {c})");
            }
        }
        let mut full = m;
        for c in 0..5 {
            let packed_column: [f64; 5] = core::array::from_fn(|k| {
                p.clone()
                    .lower_column_mut(c)
                    .get(k)
                    .copied()
                    .unwrap_or(-1.0)
            });
            let full_column: [f64; 5] =
                core::array::from_fn(|k| full.lower_column_mut(c).get(k).copied().unwrap_or(-1.0));
            assert_eq!(packed_column, full_column, "column {c}");
        }
        assert!(p.clone().lower_column_mut(5).is_empty());
        assert_eq!(p.get(5, 0), 0.0);
    }

    #[test]
    fn unpacking_gives_the_lower_triangle_over_zeros() {
        let m = symmetric();
        let mut full = SMatrix::<f64, 5, 5>::repeat(7.0);
        packed(&m).unpack_lower(&mut full);
        for r in 0..5 {
            for c in 0..5 {
                let expected = if r >= c { m[(r, c)] } else { 0.0 };
                assert_eq!(full[(r, c)], expected, "({r}, {c})");
            }
        }
    }

    #[test]
    fn the_packed_shift_moves_the_matrix_up_and_left() {
        let m = symmetric();
        for d in 0..=6 {
            let mut p = packed(&m);
            p.shift_up_left(d);
            for r in 0..5 {
                for c in 0..5 {
                    let expected = if r + d < 5 && c + d < 5 {
                        m[(r + d, c + d)]
                    } else {
                        0.0
                    };
                    assert_eq!(p.get(r, c), expected, "d = {d}, ({r}, {c})");
                }
            }
        }
    }

    /// Rows of 3 states, 2 rows each, 2 inputs per stage: state `i` has `2 i` columns.
    fn state_rows() -> StateRows<f64, 2, 2, 3, 24> {
        let mut rows = StateRows::zeros();
        for state in 1..=3 {
            for (k, v) in rows.state_mut(state).iter_mut().enumerate() {
                *v = (100 * state + k) as f64;
            }
        }
        rows
    }

    #[test]
    fn each_state_has_its_inputs_columns() {
        let rows = state_rows();
        assert!(rows.state(0).is_empty());
        assert!(rows.state(4).is_empty());
        for state in 1..=3 {
            let block = rows.state(state);
            assert_eq!(block.len(), 2 * 2 * state, "state {state}");
            assert_eq!(block[0], (100 * state) as f64);
        }
    }

    #[test]
    fn shifting_the_state_rows_drops_the_first_inputs_columns() {
        for s in 0..=4 {
            let before = state_rows();
            let mut rows = before.clone();
            rows.shift(s);
            for state in 1..=3 {
                let block = rows.state(state);
                if state + s <= 3 {
                    // Column-major, 2 rows: dropping s stages of 2 inputs drops 4 s entries.
                    let old = &before.state(state + s)[4 * s..];
                    assert_eq!(block, old, "s = {s}, state {state}");
                } else {
                    assert!(block.iter().all(|&v| v == 0.0), "s = {s}, state {state}");
                }
            }
        }
    }
}

//! Problem dimensions and the layout of the conic rows.

/// Sizes of a QCQP.
///
/// The solver works on the conic form `A_c x + s = b_c`, `s ∈ K`, whose rows are laid out as
/// `[equalities (n_eq) | general inequalities (n_ineq) | upper bounds (n) | lower bounds (n) |
/// one second-order cone of dimension rank + 2 per quadratic constraint]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Dims {
    /// Number of variables `n`.
    pub n: usize,
    /// Number of equality rows (`A` is `n_eq × n`).
    pub n_eq: usize,
    /// Number of general inequality rows (`G` is `n_ineq × n`); simple bounds are separate.
    pub n_ineq: usize,
    /// Number of quadratic constraints.
    pub n_quad: usize,
    /// Columns of each factor `L_i` (`P_i = L_i L_iᵀ`), the same for every quadratic constraint;
    /// a constraint of lower rank leaves its extra columns zero.
    pub rank: usize,
}

/// n-vectors in the workspace.
pub(crate) const N_VECTORS: usize = 12;
/// m-vectors (one entry per conic row) in the workspace.
pub(crate) const M_VECTORS: usize = 17;
/// k-vectors (one entry per Schur-complement row) in the workspace.
pub(crate) const K_VECTORS: usize = 3;
/// n_quad-vectors in the workspace.
pub(crate) const Q_VECTORS: usize = 4;

/// `a + b`, or `usize::MAX` on overflow (so that an impossible size stays impossible: an array
/// of that length fails to compile, a buffer check fails, instead of a wrapped small number).
const fn add(a: usize, b: usize) -> usize {
    match a.checked_add(b) {
        Some(v) => v,
        None => usize::MAX,
    }
}

/// `a · b`, or `usize::MAX` on overflow (see [`add`]).
const fn mul(a: usize, b: usize) -> usize {
    match a.checked_mul(b) {
        Some(v) => v,
        None => usize::MAX,
    }
}

/// Number of conic rows `m = n_eq + n_ineq + 2 n + n_quad (rank + 2)` (`usize::MAX` if that
/// overflows).
pub const fn cone_rows(n: usize, n_eq: usize, n_ineq: usize, n_quad: usize, rank: usize) -> usize {
    add(add(add(n_eq, n_ineq), mul(2, n)), mul(n_quad, add(rank, 2)))
}

/// Rows of the KKT Schur complement, `k = n_eq + n_ineq + n_quad` (`usize::MAX` on overflow).
pub const fn schur_rows(n_eq: usize, n_ineq: usize, n_quad: usize) -> usize {
    add(add(n_eq, n_ineq), n_quad)
}

/// Scalars of workspace the solver needs for these sizes:
/// `12n + 17m + 3k + k·n + k² + n_quad·n + 4·n_quad` with `m` = [`cone_rows`] and
/// `k` = [`schur_rows`]; `usize::MAX` if any step overflows (on a 32-bit target `k²` does at
/// `k = 65,536`), which no buffer can hold.
pub const fn workspace_len(
    n: usize,
    n_eq: usize,
    n_ineq: usize,
    n_quad: usize,
    rank: usize,
) -> usize {
    let m = cone_rows(n, n_eq, n_ineq, n_quad, rank);
    let k = schur_rows(n_eq, n_ineq, n_quad);
    let vectors = add(
        add(mul(N_VECTORS, n), mul(M_VECTORS, m)),
        add(mul(K_VECTORS, k), mul(Q_VECTORS, n_quad)),
    );
    add(vectors, add(add(mul(k, n), mul(k, k)), mul(n_quad, n)))
}

impl Dims {
    /// Number of conic rows (see [`cone_rows`]).
    pub const fn m(&self) -> usize {
        cone_rows(self.n, self.n_eq, self.n_ineq, self.n_quad, self.rank)
    }
    /// Dimension of each second-order cone (`rank + 2`).
    pub const fn soc_dim(&self) -> usize {
        self.rank + 2
    }
    /// First row of the general inequalities.
    pub const fn ineq_start(&self) -> usize {
        self.n_eq
    }
    /// First row of the upper-bound rows.
    pub const fn upper_start(&self) -> usize {
        self.n_eq + self.n_ineq
    }
    /// First row of the lower-bound rows.
    pub const fn lower_start(&self) -> usize {
        self.n_eq + self.n_ineq + self.n
    }
    /// First row of the second-order cones.
    pub const fn soc_start(&self) -> usize {
        self.n_eq + self.n_ineq + 2 * self.n
    }
    /// Rows of the KKT Schur complement (see [`schur_rows`]).
    pub const fn k(&self) -> usize {
        schur_rows(self.n_eq, self.n_ineq, self.n_quad)
    }
    /// Scalars of workspace needed (see [`workspace_len`]).
    pub const fn workspace_len(&self) -> usize {
        workspace_len(self.n, self.n_eq, self.n_ineq, self.n_quad, self.rank)
    }
}

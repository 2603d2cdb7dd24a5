//! Outcome of a solve: status, per-solve information and input errors.

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Status {
    /// Not solved yet (the initial value of a fresh [`Info`]).
    Unsolved,
    /// Primal residual, dual residual and gap within tolerance.
    Solved,
    /// The iteration stopped early (iteration limit or numerical trouble) at a point within
    /// `reduced_tol`.
    AlmostSolved,
    /// A certificate of primal infeasibility was found (`z ∈ K*`, `A_cᵀ z ≈ 0`, `b_cᵀ z < 0`).
    PrimalInfeasible,
    /// A certificate of dual infeasibility (an unbounded ray) was found
    /// (`P x ≈ 0`, `A_c x + s ≈ 0`, `s ∈ K`, `qᵀx < 0`).
    DualInfeasible,
    /// `max_iter` reached without any of the above.
    MaxIterations,
    /// The iteration broke down (failed factorisation, non-finite values, no progress).
    NumericalError,
}

impl Status {
    /// The snake_case name used in JSON output (`"solved"`, `"almost_solved"`, …).
    pub const fn name(self) -> &'static str {
        match self {
            Status::Unsolved => "unsolved",
            Status::Solved => "solved",
            Status::AlmostSolved => "almost_solved",
            Status::PrimalInfeasible => "primal_infeasible",
            Status::DualInfeasible => "dual_infeasible",
            Status::MaxIterations => "max_iterations",
            Status::NumericalError => "numerical_error",
        }
    }
    /// `Solved` or `AlmostSolved`: the primal point is usable.
    pub const fn has_solution(self) -> bool {
        matches!(self, Status::Solved | Status::AlmostSolved)
    }
}

/// Per-solve information.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Info<T> {
    /// How the solve ended.
    pub status: Status,
    /// Interior-point iterations taken.
    pub iterations: usize,
    /// Primal objective `½xᵀPx + qᵀx` at the returned point.
    pub objective: T,
    /// Dual objective at the returned point.
    pub dual_objective: T,
    /// Primal residual `‖A_c x + s − b_c‖∞` (unscaled) at the returned point.
    pub primal_residual: T,
    /// Dual residual `‖P x + A_cᵀ z + q‖∞` at the returned point.
    pub dual_residual: T,
    /// Duality gap `|primal objective − dual objective|`.
    pub gap: T,
    /// Complementarity measure `µ` at the last iterate.
    pub mu: T,
    /// Cholesky pivots replaced by dynamic regularisation over the solve.
    pub regularized_pivots: usize,
    /// Whether the returned point is the active-set polish of the interior-point solution
    /// (then the residuals, gap and objective are the polished point's).
    pub polished: bool,
    /// Whether the returned point came from the active-set method tried before the
    /// interior-point iteration ([`crate::qcqp::Settings::active_set`]; `iterations` is then 0).
    pub active_set: bool,
    /// Newton steps (factorisations) of the working-set method that produced the point: the
    /// active-set method's when `active_set`, else the polish's; 0 when neither did (the steps
    /// of an active-set attempt that handed over to the interior point are not counted).
    pub newton_steps: usize,
}

/// The problem data is unusable; the variant names the field and the element.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum DataError {
    /// A buffer's length does not match the dimensions (`field`, expected length).
    Length {
        /// Name of the field.
        field: &'static str,
        /// The length the dimensions require.
        expected: usize,
    },
    /// A non-finite entry (`field`, flat index).
    NonFinite {
        /// Name of the field.
        field: &'static str,
        /// Flat (row-major) index of the entry.
        index: usize,
    },
    /// A lower bound above its upper bound, or a bound that is `+∞` below / `−∞` above (index).
    Bounds {
        /// Variable index.
        index: usize,
    },
    /// A solver setting outside its range ([`Settings::check`](super::Settings::check)).
    Setting {
        /// Name of the setting (the field of [`Settings`](super::Settings)).
        field: &'static str,
        /// The range it must lie in.
        range: &'static str,
    },
}

impl core::fmt::Display for DataError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            DataError::Length { field, expected } => {
                write!(f, "`{field}` must have {expected} entries")
            }
            DataError::NonFinite { field, index } => {
                write!(f, "`{field}` has a non-finite entry at flat index {index}")
            }
            DataError::Bounds { index } => {
                write!(f, "bounds of variable {index} are inconsistent (need lower ≤ upper, lower < +∞, upper > −∞)")
            }
            DataError::Setting { field, range } => {
                write!(f, "solver setting `{field}` must be {range}")
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Status;

    #[test]
    fn only_solved_and_almost_solved_have_a_usable_point() {
        // `hmpc qcqp solve` exits 0 exactly for these.
        let all = [
            (Status::Unsolved, false),
            (Status::Solved, true),
            (Status::AlmostSolved, true),
            (Status::PrimalInfeasible, false),
            (Status::DualInfeasible, false),
            (Status::MaxIterations, false),
            (Status::NumericalError, false),
        ];
        for (status, usable) in all {
            assert_eq!(status.has_solution(), usable, "{}", status.name());
        }
    }
}

//! A primal–dual interior-point solver for convex QCQPs, `no_std`, no heap:
//!
//! minimise `½xᵀPx + qᵀx` subject to `A x = b`, `G x ≤ h`, `lower ≤ x ≤ upper` and
//! `½xᵀP_i x + q_iᵀx + r_i ≤ 0` with `P_i = L_i L_iᵀ ⪰ 0` given by its factor `L_i` (`n × rank`).
//!
//! Each quadratic constraint is the second-order cone
//! `‖(√2 L_iᵀx, 1 + q_iᵀx + r_i)‖ ≤ 1 − q_iᵀx − r_i` (square both sides: the difference is
//! `−4(½‖L_iᵀx‖² + q_iᵀx + r_i)`, and the right side is then ≥ 1 > 0), so the problem is a conic
//! QP over zero × nonnegative × second-order cones. It is solved on a homogeneous self-dual
//! embedding (infeasibility and unboundedness give certificates, not divergence) with
//! Nesterov–Todd scaling and Mehrotra's predictor–corrector, as in ECOS and Clarabel.
//! The Newton systems go through the `kkt` module: bounds stay diagonal, each quadratic cone is a
//! rank-(rank + 2) update, equalities a Schur complement, all in place with Cholesky.
//!
//! Fronts, one algorithm: [`Qcqp`] (compile-time sizes, owns everything) and
//! [`solve`] on a [`ProblemRef`] + [`Workspace`] (run-time sizes, borrowed buffers).

// Index loops over several parallel slices read more clearly than zipped iterators here, and
// negated comparisons (`!(a > b)`) are deliberate: they are also true for NaN.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

/// Development tracing: compiled only with `RUSTFLAGS="--cfg qcqp_trace"`.
macro_rules! trace {
    ($($t:tt)*) => {
        #[allow(unexpected_cfgs)]
        {
            #[cfg(qcqp_trace)]
            {
                extern crate std;
                std::eprintln!($($t)*);
            }
        }
    };
}
pub(crate) use trace;

#[cfg(feature = "active-set")]
mod active_set;
mod cones;
mod dims;
mod fixed;
mod ipm;
mod kkt;
mod linalg;
#[cfg(feature = "polish")]
mod polish;
mod problem;
mod settings;
mod status;
#[cfg(feature = "active-set")]
mod working_set;
mod workspace;

pub use dims::{cone_rows, schur_rows, workspace_len, Dims};
pub use fixed::Qcqp;
pub use ipm::{solve, Start};
pub use problem::ProblemRef;
pub use settings::{is_double_precision, Settings};
pub use status::{DataError, Info, Status};
pub use workspace::Workspace;

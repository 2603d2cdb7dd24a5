//! The QCQP back end of the MPC: a small trait, and its implementation with the crate's
//! interior-point solver ([`crate::qcqp`]) on a caller-owned buffer.
//!
//! The host implements the same trait with Clarabel (reference and benchmark).

use super::condense::HorizonQcqp;
use crate::qcqp::{solve, DataError, Dims, ProblemRef, Settings, Start, Status, Workspace};
use crate::real::{lit, Real};
use nalgebra::SVector;

/// What one solve reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveSummary<T> {
    /// How the solve ended.
    pub status: Status,
    /// Interior-point iterations (0 when the active-set method solved it).
    pub iterations: usize,
    /// Whether the active-set method tried before the interior point solved it
    /// ([`crate::qcqp::Settings::active_set`]).
    pub active_set: bool,
    /// Newton steps of the working-set method ([`crate::qcqp::Info::newton_steps`]; 0 for a
    /// solver without one).
    pub newton_steps: usize,
    /// Objective `½zᵀPz + qᵀz` (without the constant).
    pub objective: T,
}

/// A solver for the condensed horizon QCQP.
pub trait HorizonSolver<
    T,
    const NZ: usize,
    const NEQ: usize,
    const NG: usize,
    const NH: usize,
    const NRH: usize,
    const NQL: usize,
>
{
    /// Solves `problem` (which it may use as scratch but must leave mathematically
    /// unchanged), starting from `warm_start` if it can, writing the primal point into
    /// `solution`.
    fn solve(
        &mut self,
        problem: &mut HorizonQcqp<T, NZ, NEQ, NG, NH, NRH, NQL>,
        warm_start: &SVector<T, NZ>,
        solution: &mut SVector<T, NZ>,
    ) -> Result<SolveSummary<T>, DataError>;
}

/// The crate's interior-point solver on an owned buffer of `LEN ≥ Dims::workspace_len()`
/// scalars (see [`workspace_len`]).
#[derive(Clone, Debug)]
pub struct IpmSolver<T, const LEN: usize> {
    /// Solver settings.
    pub settings: Settings<T>,
    /// Start from the warm start's primal point (`true`) or cold.
    pub warm_start: bool,
    buffer: [T; LEN],
}

/// Workspace length the solver needs for the horizon QCQP with these sizes.
pub const fn workspace_len(nz: usize, neq: usize, ng: usize, nh: usize, nrh: usize) -> usize {
    Dims {
        n: nz,
        n_eq: neq,
        n_ineq: ng,
        n_quad: nh,
        rank: nrh,
    }
    .workspace_len()
}

impl<T: Real, const LEN: usize> IpmSolver<T, LEN> {
    /// A solver with `settings`.
    pub fn new(settings: Settings<T>) -> Self {
        Self {
            settings,
            warm_start: true,
            buffer: [lit(0.0); LEN],
        }
    }
}

impl<
        T: Real,
        const LEN: usize,
        const NZ: usize,
        const NEQ: usize,
        const NG: usize,
        const NH: usize,
        const NRH: usize,
        const NQL: usize,
    > HorizonSolver<T, NZ, NEQ, NG, NH, NRH, NQL> for IpmSolver<T, LEN>
{
    fn solve(
        &mut self,
        problem: &mut HorizonQcqp<T, NZ, NEQ, NG, NH, NRH, NQL>,
        warm_start: &SVector<T, NZ>,
        solution: &mut SVector<T, NZ>,
    ) -> Result<SolveSummary<T>, DataError> {
        let start = self.warm_start.then_some(warm_start);
        solve_in(&mut self.buffer, &self.settings, problem, start, solution)
    }
}

/// [`IpmSolver`] with its workspace on the stack, for the duration of each solve only: the
/// same solves, bit for bit, without `LEN` scalars of static RAM. On a microcontroller that
/// memory is then shared with what the linearisation before the solve needs of the stack (its
/// dual-number model terms), instead of being reserved next to it: peak stack grows only by
/// what the solve needs beyond the linearisation's peak (`reports/firmware.md`).
#[derive(Clone, Copy, Debug)]
pub struct StackIpmSolver<T, const LEN: usize> {
    /// Solver settings.
    pub settings: Settings<T>,
    /// Start from the warm start's primal point (`true`) or cold.
    pub warm_start: bool,
}

impl<T: Real, const LEN: usize> StackIpmSolver<T, LEN> {
    /// A solver with `settings`.
    pub fn new(settings: Settings<T>) -> Self {
        Self {
            settings,
            warm_start: true,
        }
    }
}

impl<
        T: Real,
        const LEN: usize,
        const NZ: usize,
        const NEQ: usize,
        const NG: usize,
        const NH: usize,
        const NRH: usize,
        const NQL: usize,
    > HorizonSolver<T, NZ, NEQ, NG, NH, NRH, NQL> for StackIpmSolver<T, LEN>
{
    // Not inlined: in the caller's frame the workspace would sit on the stack under the
    // linearisation too.
    #[inline(never)]
    fn solve(
        &mut self,
        problem: &mut HorizonQcqp<T, NZ, NEQ, NG, NH, NRH, NQL>,
        warm_start: &SVector<T, NZ>,
        solution: &mut SVector<T, NZ>,
    ) -> Result<SolveSummary<T>, DataError> {
        let mut buffer = [lit::<T>(0.0); LEN];
        let start = self.warm_start.then_some(warm_start);
        solve_in(&mut buffer, &self.settings, problem, start, solution)
    }
}

/// One solve of the horizon QCQP on `buffer`, from `warm_start`'s primal point if given, else
/// cold.
fn solve_in<
    T: Real,
    const NZ: usize,
    const NEQ: usize,
    const NG: usize,
    const NH: usize,
    const NRH: usize,
    const NQL: usize,
>(
    buffer: &mut [T],
    settings: &Settings<T>,
    problem: &mut HorizonQcqp<T, NZ, NEQ, NG, NH, NRH, NQL>,
    warm_start: Option<&SVector<T, NZ>>,
    solution: &mut SVector<T, NZ>,
) -> Result<SolveSummary<T>, DataError> {
    let active = problem.active_hierarchy.min(NH);
    let dims = Dims {
        n: NZ,
        n_eq: NEQ,
        n_ineq: NG,
        n_quad: active,
        rank: NRH,
    };
    let quad_l = problem
        .quad_l
        .as_slice()
        .get(..active * NRH * NZ)
        .unwrap_or(&[]);
    let quad_q = problem.quad_q.as_slice().get(..active * NZ).unwrap_or(&[]);
    let quad_r = problem.quad_r.as_slice().get(..active).unwrap_or(&[]);
    let mut problem_ref = ProblemRef {
        dims,
        p: problem.p.as_mut_slice(),
        q: problem.q.as_slice(),
        a: problem.a_t.as_slice(),
        b: problem.b.as_slice(),
        g: problem.g_t.as_slice(),
        h: problem.h.as_slice(),
        lower: problem.lower.as_slice(),
        upper: problem.upper.as_slice(),
        quad_l,
        quad_q,
        quad_r,
    };
    let mut ws = Workspace::from_buffer(dims, buffer)?;
    let start = match warm_start {
        Some(warm) => {
            for (x, w) in ws.x_mut().iter_mut().zip(warm.iter()) {
                *x = *w;
            }
            Start::WarmPrimal
        }
        None => Start::Cold,
    };
    let info = solve(&mut problem_ref, &mut ws, settings, start)?;
    for (s, x) in solution.iter_mut().zip(ws.x().iter()) {
        *s = *x;
    }
    Ok(SolveSummary {
        status: info.status,
        iterations: info.iterations,
        active_set: info.active_set,
        newton_steps: info.newton_steps,
        objective: info.objective,
    })
}

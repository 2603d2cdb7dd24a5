//! The paper scenario's nominal (`N + N_p + 1` stages of IK state `x^d` and WBC input
//! `u^d = [Γ^d; F^d_c]`), computed at build time in f64 by the same `hmpc-core` code the host
//! runs (`build.rs`) and rounded to [`Real`] at compile time: a table in flash, not a
//! generator on board. [`PaperNominal`] serves it to the MPC with the task references of the
//! trajectory.
//!
//! Why not generate it on board: the nominal is not part of the control loop (the paper
//! computes it offline), and in f32 the IK takes another path through the elbow's singularity
//! near the end of the run (up to 0.25 rad from the f64 one), which the plans then read.

use crate::real::{to_real, Real};
use hmpc_core::mpc::controller::{NominalPoint, NominalSource};
use hmpc_core::mpc::tasks::stacked_reference;
use hmpc_core::task::{LinearTrajectory, TaskSet};

// Read only at compile time (to build `STAGES`): as a `const` it never reaches flash.
#[allow(clippy::large_const_arrays)]
mod table {
    include!(concat!(env!("OUT_DIR"), "/nominal.rs"));
}

/// Joints of the paper's robot.
const NQ: usize = 8;
/// Numbers per stage: `q`, `q̇`, `Γ`, `F_c`.
pub const WIDTH: usize = table::WIDTH;

/// The stages by sample index.
pub static STAGES: [[Real; WIDTH]; table::STAGES.len()] = to_real(&table::STAGES);

/// `(q^d, q̇^d)` of stage `index`, if the table has it.
pub fn state(index: usize) -> Option<(&'static [Real], &'static [Real])> {
    let row = STAGES.get(index)?;
    Some((&row[..NQ], &row[NQ..2 * NQ]))
}

/// The shipped nominal with the paper's task references, as the MPC reads it.
#[cfg_attr(not(feature = "mpc"), allow(dead_code))] // the MPC's (feature `mpc`)
pub struct PaperNominal<'a> {
    /// The tasks (their rows order the stacked reference).
    pub tasks: &'a TaskSet<Real, 2>,
    /// The task trajectory.
    pub trajectory: &'a LinearTrajectory<Real, 2>,
    /// Sample period, seconds.
    pub dt: Real,
}

impl<const NX: usize, const NU: usize, const NT: usize> NominalSource<Real, NX, NU, NT>
    for PaperNominal<'_>
{
    fn point(&self, index: usize, out: &mut NominalPoint<Real, NX, NU, NT>) -> bool {
        let Some(row) = STAGES.get(index) else {
            return false;
        };
        if NX + NU != WIDTH {
            return false;
        }
        for (dst, src) in out.state.iter_mut().zip(&row[..NX]) {
            *dst = *src;
        }
        for (dst, src) in out.input.iter_mut().zip(&row[NX..]) {
            *dst = *src;
        }
        let t = index as Real * self.dt;
        stacked_reference(self.tasks, self.trajectory, t, &mut out.reference).is_ok()
    }
}

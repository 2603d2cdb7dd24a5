//! A [`NominalSource`] over precomputed nominal stages (from
//! [`crate::nominal::NominalGenerator`]) and the task trajectory.
//!
//! The table must cover every sample a horizon reads: `N + N_p + 1` stages for a run of
//! `N` samples (the generator already holds the final task point past `t_f`).

use super::controller::{NominalPoint, NominalSource};
use super::tasks::stacked_reference;
use crate::nominal::NominalStage;
use crate::real::{lit, Real};
use crate::task::{TaskSet, TaskTrajectory};

/// Precomputed nominal stages plus the trajectory their references come from.
pub struct NominalTable<
    'a,
    T: Real,
    Tr,
    const NQ: usize,
    const NA: usize,
    const NC: usize,
    const K: usize,
> {
    /// Stages by sample index (`stages[i].index == i`).
    pub stages: &'a [NominalStage<T, NQ, NA, NC, K>],
    /// The tasks, highest priority first.
    pub tasks: &'a TaskSet<T, K>,
    /// The task trajectory.
    pub trajectory: &'a Tr,
    /// Time of sample 0, seconds.
    pub t0: T,
    /// Sample period, seconds.
    pub dt: T,
}

impl<
        T: Real,
        Tr: TaskTrajectory<T>,
        const NQ: usize,
        const NA: usize,
        const NC: usize,
        const K: usize,
        const NX: usize,
        const NU: usize,
        const NT: usize,
    > NominalSource<T, NX, NU, NT> for NominalTable<'_, T, Tr, NQ, NA, NC, K>
{
    fn point(&self, index: usize, out: &mut NominalPoint<T, NX, NU, NT>) -> bool {
        let Some(stage) = self.stages.get(index) else {
            return false;
        };
        if NX != 2 * NQ || NU != NA + NC {
            return false;
        }
        for j in 0..NQ {
            out.state[j] = stage.q[j];
            out.state[NQ + j] = stage.qd[j];
        }
        stage.input_into(out.input.as_mut_slice());
        let t = self.t0 + lit::<T>(index as f64) * self.dt;
        stacked_reference(self.tasks, self.trajectory, t, &mut out.reference).is_ok()
    }
}

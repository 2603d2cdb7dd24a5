//! From the task set of [`crate::task`] (tasks with up to three rows each) to the stacked task
//! rows the linearisation works on.

use crate::linearise::{StackedReference, TaskRow};
use crate::real::Real;
use crate::task::{TaskSet, TaskTrajectory};

/// Why the tasks could not be stacked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum StackError {
    /// The tasks have a different total number of rows than `NT`.
    RowCount,
    /// The trajectory has no reference for a task of the set.
    MissingReference,
}

/// The rows of `set`, highest priority first; task `k` gets level `k`.
pub fn stack_rows<T: Real, const K: usize, const NT: usize>(
    set: &TaskSet<T, K>,
) -> Result<[TaskRow<T>; NT], StackError> {
    let mut rows = [TaskRow::zeros(); NT];
    let mut n = 0;
    for (level, task) in set.tasks().iter().enumerate() {
        for (r, axis) in task.axes().iter().enumerate() {
            let slot = rows.get_mut(n).ok_or(StackError::RowCount)?;
            *slot = TaskRow {
                frame: task.frame,
                axis: axis.index(),
                level,
                kp: task.kp[r],
                kv: task.kv[r],
                weight: task.weight,
            };
            n += 1;
        }
    }
    if n == NT {
        Ok(rows)
    } else {
        Err(StackError::RowCount)
    }
}

/// The stacked reference of every row of `set` at time `t`.
pub fn stacked_reference<T: Real, const K: usize, const NT: usize>(
    set: &TaskSet<T, K>,
    trajectory: &impl TaskTrajectory<T>,
    t: T,
    out: &mut StackedReference<T, NT>,
) -> Result<(), StackError> {
    let mut n = 0;
    for (k, task) in set.tasks().iter().enumerate() {
        let reference = trajectory
            .reference(k, t)
            .ok_or(StackError::MissingReference)?;
        for r in 0..task.dim() {
            if n >= NT {
                return Err(StackError::RowCount);
            }
            out.position[n] = reference.position[r];
            out.velocity[n] = reference.velocity[r];
            out.acceleration[n] = reference.acceleration[r];
            n += 1;
        }
    }
    if n == NT {
        Ok(())
    } else {
        Err(StackError::RowCount)
    }
}

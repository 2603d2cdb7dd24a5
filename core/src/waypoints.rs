//! Piecewise-linear task references through timed waypoints: what a scenario file describes.
//!
//! Each task has its own waypoints `(t_0, p_0), (t_1, p_1), …` with strictly increasing times.
//! Between two waypoints the reference moves on the straight line at constant velocity
//! (zero feed-forward acceleration); before the first waypoint it rests at the first point and
//! from the last one on at the last point. Two waypoints per task are the paper's §IV
//! trajectories: on one segment the arithmetic is the same as
//! [`LinearTrajectory`](crate::task::LinearTrajectory)'s, so the two give identical references.

use crate::real::{is_positive, lit, Real};
use crate::task::{TaskReference, TaskTrajectory, MAX_TASK_DIM};
use nalgebra::SVector;

/// One waypoint of one task: the reference passes `position` at time `t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Waypoint<T: Real> {
    /// Time, seconds.
    pub t: T,
    /// Position in the task's selected coordinates (unused rows zero).
    pub position: SVector<T, MAX_TASK_DIM>,
}

/// Why a waypoint was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum WaypointError {
    /// The task index is at or past `K`.
    UnknownTask,
    /// The task already holds `W` waypoints.
    CapacityExceeded,
    /// The time or a coordinate is NaN or infinite.
    NonFinite,
    /// The time is not after the task's previous waypoint.
    TimeNotIncreasing,
}

/// Piecewise-linear references of `K` tasks, at most `W` waypoints each.
#[derive(Clone, Debug, PartialEq)]
pub struct Waypoints<T: Real, const K: usize, const W: usize> {
    tasks: [heapless::Vec<Waypoint<T>, W>; K],
}

impl<T: Real, const K: usize, const W: usize> Default for Waypoints<T, K, W> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real, const K: usize, const W: usize> Waypoints<T, K, W> {
    /// No waypoints: every task's reference is absent until it has one.
    pub fn new() -> Self {
        Self {
            tasks: core::array::from_fn(|_| heapless::Vec::new()),
        }
    }

    /// Appends a waypoint to task `task` (priority index), after its previous ones in time.
    pub fn push(
        &mut self,
        task: usize,
        t: T,
        position: SVector<T, MAX_TASK_DIM>,
    ) -> Result<(), WaypointError> {
        let points = self.tasks.get_mut(task).ok_or(WaypointError::UnknownTask)?;
        if !t.is_finite() || !position.iter().all(|v| v.is_finite()) {
            return Err(WaypointError::NonFinite);
        }
        if let Some(last) = points.last() {
            if !is_positive(t - last.t) {
                return Err(WaypointError::TimeNotIncreasing);
            }
        }
        points
            .push(Waypoint { t, position })
            .map_err(|_| WaypointError::CapacityExceeded)
    }

    /// The waypoints of task `task`, in time order (empty past the known tasks).
    pub fn of(&self, task: usize) -> &[Waypoint<T>] {
        self.tasks.get(task).map_or(&[], |p| p.as_slice())
    }
}

impl<T: Real, const K: usize, const W: usize> TaskTrajectory<T> for Waypoints<T, K, W> {
    fn reference(&self, task: usize, t: T) -> Option<TaskReference<T>> {
        let points = self.tasks.get(task)?;
        let (first, last) = (points.first()?, points.last()?);
        if t < first.t {
            return Some(TaskReference::at_rest(first.position));
        }
        // The segment [a, b) holding t; from the last waypoint on, rest there.
        let Some(pair) = points.windows(2).find(|w| t < w[1].t) else {
            return Some(TaskReference::at_rest(last.position));
        };
        let (a, b) = (&pair[0], &pair[1]);
        let duration = b.t - a.t;
        let s = (t - a.t) / duration;
        let delta = b.position - a.position;
        Some(TaskReference {
            position: a.position + delta * s,
            velocity: delta / duration,
            acceleration: SVector::from_element(lit(0.0)),
        })
    }
}

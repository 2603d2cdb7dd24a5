//! Tasks as data: which frame, which of its Cartesian rows, which gains, in which priority.
//!
//! A task controls up to three rows (x, y, z) of a task frame's origin position in the base
//! frame. Task vectors (`x_k`, references, errors) are in *selected* coordinates: entry `r` is
//! axis `axes[r]`; entries past [`Task::dim`] are unused and kept at zero. A [`TaskSet`] lists
//! tasks from highest to lowest priority (`x_1 ≫ x_2 ≫ …`), with capacity `NT` fixed in the type.

use crate::model::FrameKinematics;
use crate::real::{is_nonnegative, is_positive, lit, Real};
use nalgebra::{SMatrix, SVector};

/// Maximum number of rows one task controls.
pub const MAX_TASK_DIM: usize = 3;

/// A Cartesian axis of the base frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Axis {
    /// Base-frame x.
    X,
    /// Base-frame y.
    Y,
    /// Base-frame z.
    Z,
}

impl Axis {
    /// Row of this axis in a 3-vector.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }

    /// Lower-case name, e.g. `"x"`.
    pub fn name(self) -> &'static str {
        match self {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
        }
    }
}

/// Why a task or task set could not be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum TaskError {
    /// No axes, or more than [`MAX_TASK_DIM`].
    BadDimension,
    /// The same axis listed twice.
    RepeatedAxis,
    /// A gain was negative or non-finite.
    BadGain,
    /// The task set is full (capacity `NT`).
    CapacityExceeded,
}

/// One task: a frame's position rows with PD gains (paper (16)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Task<T: Real> {
    /// A human-readable name, e.g. `"wrist"` (used in logs and reports).
    pub name: &'static str,
    /// Index of the task frame in the model's `TASK_FRAMES`.
    pub frame: usize,
    axes: [Axis; MAX_TASK_DIM],
    dim: usize,
    /// Proportional gains `K_p` per selected row (unused rows zero).
    pub kp: SVector<T, MAX_TASK_DIM>,
    /// Derivative gains `K_v` per selected row (unused rows zero).
    pub kv: SVector<T, MAX_TASK_DIM>,
    /// Weight of the task's error in the MPC cost (with `TaskWeight::PerTask`; 1 unless set
    /// by [`Self::with_weight`]). The WBC and the nominal, strictly prioritised, do not use it.
    pub weight: T,
}

impl<T: Real> Task<T> {
    /// A task on `frame` controlling `axes` with diagonal gains `kp`, `kv` (one per axis).
    pub fn new(
        name: &'static str,
        frame: usize,
        axes: &[Axis],
        kp: &[T],
        kv: &[T],
    ) -> Result<Self, TaskError> {
        let dim = axes.len();
        if dim == 0 || dim > MAX_TASK_DIM || kp.len() != dim || kv.len() != dim {
            return Err(TaskError::BadDimension);
        }
        let mut stored = [Axis::X; MAX_TASK_DIM];
        for (i, a) in axes.iter().enumerate() {
            if axes.iter().take(i).any(|b| b == a) {
                return Err(TaskError::RepeatedAxis);
            }
            stored[i] = *a;
        }
        let mut kp_v = SVector::<T, MAX_TASK_DIM>::from_element(lit(0.0));
        let mut kv_v = kp_v;
        for i in 0..dim {
            let (p, v) = (kp[i], kv[i]);
            if !is_nonnegative(p) || !is_nonnegative(v) || !crate::real::is_finite(p + v) {
                return Err(TaskError::BadGain);
            }
            kp_v[i] = p;
            kv_v[i] = v;
        }
        Ok(Self {
            name,
            frame,
            axes: stored,
            dim,
            kp: kp_v,
            kv: kv_v,
            weight: lit(1.0),
        })
    }

    /// This task with cost weight `weight` (≥ 0, finite).
    pub fn with_weight(mut self, weight: T) -> Result<Self, TaskError> {
        if !is_nonnegative(weight) || !crate::real::is_finite(weight) {
            return Err(TaskError::BadGain);
        }
        self.weight = weight;
        Ok(self)
    }

    /// Number of controlled rows.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The controlled axes, in order.
    pub fn axes(&self) -> &[Axis] {
        self.axes.get(..self.dim).unwrap_or(&[])
    }

    /// Selected rows of a 3-vector (unused entries zero).
    pub fn select(&self, v: &SVector<T, 3>) -> SVector<T, MAX_TASK_DIM> {
        let mut out = SVector::<T, MAX_TASK_DIM>::from_element(lit(0.0));
        for (r, a) in self.axes().iter().enumerate() {
            out[r] = v[a.index()];
        }
        out
    }

    /// Selected position, Jacobian rows and `J̇ q̇` rows of a frame's kinematics.
    pub fn select_kinematics<const NQ: usize>(
        &self,
        kin: &FrameKinematics<T, NQ>,
        position: &mut SVector<T, MAX_TASK_DIM>,
        jacobian: &mut SMatrix<T, MAX_TASK_DIM, NQ>,
        bias: &mut SVector<T, MAX_TASK_DIM>,
    ) {
        *position = self.select(&kin.position);
        *bias = self.select(&kin.bias);
        jacobian.fill(lit(0.0));
        for (r, a) in self.axes().iter().enumerate() {
            jacobian.row_mut(r).copy_from(&kin.jacobian.row(a.index()));
        }
    }
}

/// The desired motion of one task at one instant, in selected coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaskReference<T: Real> {
    /// `x^d`.
    pub position: SVector<T, MAX_TASK_DIM>,
    /// `ẋ^d`.
    pub velocity: SVector<T, MAX_TASK_DIM>,
    /// `ẍ^d` (feed-forward; the paper's (16) has none, linear trajectories give zero).
    pub acceleration: SVector<T, MAX_TASK_DIM>,
}

impl<T: Real> TaskReference<T> {
    /// Hold `position` at rest.
    pub fn at_rest(position: SVector<T, MAX_TASK_DIM>) -> Self {
        let z = SVector::from_element(lit(0.0));
        Self {
            position,
            velocity: z,
            acceleration: z,
        }
    }
}

/// Prioritised tasks, highest priority first, at most `NT`.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskSet<T: Real, const NT: usize> {
    tasks: heapless::Vec<Task<T>, NT>,
}

impl<T: Real, const NT: usize> Default for TaskSet<T, NT> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real, const NT: usize> TaskSet<T, NT> {
    /// An empty set.
    pub fn new() -> Self {
        Self {
            tasks: heapless::Vec::new(),
        }
    }

    /// Appends `task` below every task already in the set.
    pub fn push(&mut self, task: Task<T>) -> Result<(), TaskError> {
        self.tasks
            .push(task)
            .map_err(|_| TaskError::CapacityExceeded)
    }

    /// The tasks, highest priority first.
    pub fn tasks(&self) -> &[Task<T>] {
        &self.tasks
    }

    /// Number of tasks.
    pub fn len(&self) -> usize {
        self.tasks.len()
    }

    /// True when there is no task.
    pub fn is_empty(&self) -> bool {
        self.tasks.is_empty()
    }
}

/// Task references as a function of time: what the nominal generator and the controllers read.
pub trait TaskTrajectory<T: Real> {
    /// Reference of task `task` (priority index) at time `t` seconds; `None` past the known
    /// tasks.
    fn reference(&self, task: usize, t: T) -> Option<TaskReference<T>>;
}

/// Straight-line motion from `start` to `end` of each task over `[t0, tf]`, held at `end`
/// (at rest) afterwards and at `start` before — the paper's §IV trajectories.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearTrajectory<T: Real, const NT: usize> {
    /// Start point of each task (selected coordinates).
    pub start: [SVector<T, MAX_TASK_DIM>; NT],
    /// End point of each task.
    pub end: [SVector<T, MAX_TASK_DIM>; NT],
    /// Start time, seconds.
    pub t0: T,
    /// End time, seconds (`> t0`).
    pub tf: T,
}

impl<T: Real, const NT: usize> TaskTrajectory<T> for LinearTrajectory<T, NT> {
    fn reference(&self, task: usize, t: T) -> Option<TaskReference<T>> {
        let (start, end) = (self.start.get(task)?, self.end.get(task)?);
        let duration = self.tf - self.t0;
        if !is_positive(duration) {
            return Some(TaskReference::at_rest(*end));
        }
        if t < self.t0 {
            return Some(TaskReference::at_rest(*start));
        }
        if t >= self.tf {
            return Some(TaskReference::at_rest(*end));
        }
        let s = (t - self.t0) / duration;
        let delta = end - start;
        Some(TaskReference {
            position: start + delta * s,
            velocity: delta / duration,
            acceleration: SVector::from_element(lit(0.0)),
        })
    }
}

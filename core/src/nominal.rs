//! Nominal trajectories from inverse kinematics and WBC, paper (34)–(35).
//!
//! From `q_i` the next nominal configuration solves the prioritised IK towards the task
//! references at `t_{i+1} = t_0 + (i+1) Δt`, keeping the loops closed:
//!
//! ```text
//! Δq_0 = −J_c⁺ f_c(q),   P_0 = I − J_c⁺ J_c          (constraint first: `docs/paper-notes.md`)
//! Δq_k = (J_k P_{k−1})⁺ (x_k^d(t_{i+1}) − f_k(q) − J_k Σ_{j<k} Δq_j)
//! P_k  = P_{k−1} − (J_k P_{k−1})⁺ (J_k P_{k−1})
//! q ← q + Σ_k Δq_k
//! ```
//!
//! Deviations from (34), each for accuracy (see `docs/paper-notes.md`): the projector starts at
//! the constraint null space instead of `I`, with a Newton correction of the loop residual;
//! the task increment is measured from the nominal's own task position `f_k(q)` rather than from
//! `x_k^d(t_i)` (so errors do not accumulate); each task is compensated by the sum of all
//! higher steps, not only the previous one; the step is repeated up to
//! [`NominalSettings::newton_iterations`] times (one iteration is the paper's scheme); and
//! then up to [`NominalSettings::top_task_iterations`] more correct the constraints and the
//! highest-priority task alone, so that it holds to rounding (a lower task's damped step lies in
//! its null space only to first order).
//! Velocities are the difference over `Δt` (35): `q̇_{i+1} = (q_{i+1} − q_i) / Δt`.
//!
//! The input reference `u_i^d = [Γ_i^d; F_{c,i}^d]` is the hierarchical WBC at the nominal
//! state `(q_i^d, q̇_i^d)` with the references at `t_i` (as the paper proposes after (35)).
//!
//! [`NominalGenerator::fill_window`] fills caller-provided stages for indices
//! `start, start + 1, …`; it keeps the IK state of the last window start, so the receding-horizon
//! pattern (`start` increasing by `N_e`) costs `N_e` IK steps plus the window itself.

use crate::model::{FrameKinematics, ModelError, RobotModel};
use crate::real::{abs, all_finite, is_positive, lit, Real};
use crate::spd::{cholesky_in_place, cholesky_solve_in_place, default_tolerance, FactorError};
use crate::task::{TaskSet, TaskTrajectory, MAX_TASK_DIM};
use crate::wbc::{Wbc, WbcError, WbcSettings};
use nalgebra::{SMatrix, SVector};

const D: usize = MAX_TASK_DIM;

/// Settings of the nominal generator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NominalSettings<T> {
    /// Start time `t_0` of index 0, seconds.
    pub t0: T,
    /// Sample period `Δt`, seconds (> 0).
    pub dt: T,
    /// IK iterations per sample (≥ 1; 1 is the paper's single step; default 10, most samples
    /// stop after a few on `step_tolerance`).
    pub newton_iterations: usize,
    /// After those, up to this many iterations on the constraints and the highest-priority
    /// task alone (default 10; 0 = none). A lower task's step is in the top task's null space
    /// only to first order: near a lower task's singularity its damped step is large, and its
    /// second-order part moved the paper's wrist by up to 1.8 cm (f64, past the run's end) and
    /// from `t = 0.77 s` in f32. These steps restore the top task (then within 1e-15 m in
    /// f64 and 1e-7 m in f32 over the paper's nominal).
    pub top_task_iterations: usize,
    /// Stop iterating (each phase) when `max |Δq|` falls below this, radians.
    pub step_tolerance: T,
    /// Damping of the highest-priority task's pseudo-inverse, relative to its Gram matrix's
    /// largest diagonal entry (tiny: the top task must be tracked exactly where reachable).
    pub top_task_damping: T,
    /// Damping of lower-priority tasks' pseudo-inverses (relative, default `1e-2`), so a task
    /// that the higher ones make unreachable moves to its damped least-squares best instead of
    /// blowing up. On the paper scenario the elbow becomes unreachable at `t ≈ 0.66 s` (the
    /// forearm straightens, `pitch2 → 0`); with `1e-3` the IK overshoots through that
    /// singularity and loses the wrist by 3 cm, with `1e-2` the wrist stays within 2e-7 m.
    pub lower_task_damping: T,
    /// Relative pivot tolerance of the factorisations.
    pub relative_tolerance: T,
    /// WBC settings for the input reference.
    pub wbc: WbcSettings<T>,
}

impl<T: Real> NominalSettings<T> {
    /// Defaults for sample period `dt` starting at `t0 = 0`.
    pub fn with_period(dt: T) -> Self {
        Self {
            t0: lit(0.0),
            dt,
            newton_iterations: 10,
            top_task_iterations: 10,
            step_tolerance: lit(1e-10),
            top_task_damping: lit(1e-10),
            lower_task_damping: lit(1e-2),
            relative_tolerance: default_tolerance(),
            wbc: WbcSettings::default(),
        }
    }
}

/// Why the nominal could not be generated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum NominalError {
    /// A model query failed.
    Model(ModelError),
    /// `J_c J_cᵀ` is singular at sample `index`.
    ConstraintRankDeficient {
        /// Sample index.
        index: usize,
    },
    /// Task `task`'s projected Gram matrix is singular at sample `index`.
    TaskSingular {
        /// Sample index.
        index: usize,
        /// Priority index of the task.
        task: usize,
    },
    /// The trajectory has no reference for task `task`.
    MissingReference {
        /// Priority index of the task.
        task: usize,
    },
    /// The WBC for the input reference failed at sample `index`.
    Wbc {
        /// Sample index.
        index: usize,
        /// The WBC's error.
        error: WbcError,
    },
    /// Non-finite numbers appeared (or were given) at sample `index`.
    NonFinite {
        /// Sample index.
        index: usize,
    },
    /// `dt ≤ 0`, zero iterations, or negative tolerances.
    BadSettings,
}

impl From<ModelError> for NominalError {
    fn from(e: ModelError) -> Self {
        Self::Model(e)
    }
}

/// One nominal stage: the state `x_i^d`, the input `u_i^d`, and the task quantities the MPC
/// linearises around.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NominalStage<T: Real, const NQ: usize, const NA: usize, const NC: usize, const NT: usize>
{
    /// Sample index `i`.
    pub index: usize,
    /// `t_i`, seconds.
    pub time: T,
    /// `q_i^d`.
    pub q: SVector<T, NQ>,
    /// `q̇_i^d`.
    pub qd: SVector<T, NQ>,
    /// `Γ_i^d` (WBC on the nominal).
    pub gamma: SVector<T, NA>,
    /// `F_{c,i}^d`, the constraint force (3) under `Γ_i^d`.
    pub constraint_force: SVector<T, NC>,
    /// `f_k(q_i^d)` per task, selected coordinates.
    pub task_position: [SVector<T, D>; NT],
    /// `r_k = x_k^d(t_i) − f_k(q_i^d)`: zero where the nominal reaches the task.
    pub task_residual: [SVector<T, D>; NT],
    /// `‖f_c(q_i^d)‖`.
    pub loop_residual: T,
}

impl<T: Real, const NQ: usize, const NA: usize, const NC: usize, const NT: usize>
    NominalStage<T, NQ, NA, NC, NT>
{
    /// An all-zero stage (for initialising buffers).
    pub fn zeros() -> Self {
        let z = lit::<T>(0.0);
        Self {
            index: 0,
            time: z,
            q: SVector::from_element(z),
            qd: SVector::from_element(z),
            gamma: SVector::from_element(z),
            constraint_force: SVector::from_element(z),
            task_position: [SVector::from_element(z); NT],
            task_residual: [SVector::from_element(z); NT],
            loop_residual: z,
        }
    }

    /// `u_i^d = [Γ; F_c]` written into `u` (length `NA + NC`; extra entries untouched).
    pub fn input_into(&self, u: &mut [T]) {
        for (dst, src) in u
            .iter_mut()
            .zip(self.gamma.iter().chain(self.constraint_force.iter()))
        {
            *dst = *src;
        }
    }
}

/// Caller-owned workspace of the nominal generator; also holds the IK cursor.
#[derive(Clone, Debug)]
pub struct NominalGenerator<
    T: Real,
    const NQ: usize,
    const NA: usize,
    const NC: usize,
    const NT: usize,
> {
    q0: SVector<T, NQ>,
    qd0: SVector<T, NQ>,
    cursor_q: SVector<T, NQ>,
    cursor_qd: SVector<T, NQ>,
    cursor_index: usize,
    /// The WBC used for the input reference (its last evaluation is the last stage's).
    pub wbc: Wbc<T, NQ, NA, NC, NT>,
    kinematics: FrameKinematics<T, NQ>,
    residual: SVector<T, NC>,
    jc: SMatrix<T, NC, NQ>,
    jc_t: SMatrix<T, NQ, NC>,
    jc_pinv_t: SMatrix<T, NC, NQ>,
    gram_c: SMatrix<T, NC, NC>,
    projector: SMatrix<T, NQ, NQ>,
    step: SVector<T, NQ>,
    task_position: SVector<T, D>,
    task_jacobian: SMatrix<T, D, NQ>,
    task_bias: SVector<T, D>,
    projected: SMatrix<T, D, NQ>,
    projected_t: SMatrix<T, NQ, D>,
    pinv_t: SMatrix<T, D, NQ>,
    gram: SMatrix<T, D, D>,
    error: SVector<T, D>,
}

impl<T: Real, const NQ: usize, const NA: usize, const NC: usize, const NT: usize>
    NominalGenerator<T, NQ, NA, NC, NT>
{
    /// A generator starting at the initial state `(q_0, q̇_0)` (index 0).
    pub fn new(q0: SVector<T, NQ>, qd0: SVector<T, NQ>) -> Self {
        let z = lit::<T>(0.0);
        Self {
            q0,
            qd0,
            cursor_q: q0,
            cursor_qd: qd0,
            cursor_index: 0,
            wbc: Wbc::new(),
            kinematics: FrameKinematics::zeros(),
            residual: SVector::from_element(z),
            jc: SMatrix::from_element(z),
            jc_t: SMatrix::from_element(z),
            jc_pinv_t: SMatrix::from_element(z),
            gram_c: SMatrix::from_element(z),
            projector: SMatrix::from_element(z),
            step: SVector::from_element(z),
            task_position: SVector::from_element(z),
            task_jacobian: SMatrix::from_element(z),
            task_bias: SVector::from_element(z),
            projected: SMatrix::from_element(z),
            projected_t: SMatrix::from_element(z),
            pinv_t: SMatrix::from_element(z),
            gram: SMatrix::from_element(z),
            error: SVector::from_element(z),
        }
    }

    /// Restarts from a new initial state.
    pub fn reset(&mut self, q0: SVector<T, NQ>, qd0: SVector<T, NQ>) {
        self.q0 = q0;
        self.qd0 = qd0;
        self.cursor_q = q0;
        self.cursor_qd = qd0;
        self.cursor_index = 0;
    }

    /// Fills `out[j]` with nominal stage `start + j` for every `j < out.len()`.
    /// Indices past the trajectory's end follow the trajectory's hold behaviour.
    pub fn fill_window<R, Tr>(
        &mut self,
        model: &R,
        tasks: &TaskSet<T, NT>,
        trajectory: &Tr,
        settings: &NominalSettings<T>,
        start: usize,
        out: &mut [NominalStage<T, NQ, NA, NC, NT>],
    ) -> Result<(), NominalError>
    where
        R: RobotModel<NQ, NA, NC>,
        Tr: TaskTrajectory<T>,
    {
        check_settings(settings)?;
        if !all_finite(&self.q0) || !all_finite(&self.qd0) {
            return Err(NominalError::NonFinite { index: 0 });
        }
        if start < self.cursor_index {
            self.cursor_q = self.q0;
            self.cursor_qd = self.qd0;
            self.cursor_index = 0;
        }
        while self.cursor_index < start {
            let previous = self.cursor_q;
            let mut next = previous;
            self.ik_step(
                model,
                tasks,
                trajectory,
                settings,
                self.cursor_index + 1,
                &mut next,
            )?;
            self.cursor_qd = (next - previous) / settings.dt;
            self.cursor_q = next;
            self.cursor_index += 1;
        }
        let (mut q, mut qd) = (self.cursor_q, self.cursor_qd);
        let count = out.len();
        for (j, stage) in out.iter_mut().enumerate() {
            let index = start + j;
            self.stage_at(model, tasks, trajectory, settings, index, &q, &qd, stage)?;
            if j + 1 < count {
                let mut next = q;
                self.ik_step(model, tasks, trajectory, settings, index + 1, &mut next)?;
                qd = (next - q) / settings.dt;
                q = next;
            }
        }
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn stage_at<R, Tr>(
        &mut self,
        model: &R,
        tasks: &TaskSet<T, NT>,
        trajectory: &Tr,
        settings: &NominalSettings<T>,
        index: usize,
        q: &SVector<T, NQ>,
        qd: &SVector<T, NQ>,
        stage: &mut NominalStage<T, NQ, NA, NC, NT>,
    ) -> Result<(), NominalError>
    where
        R: RobotModel<NQ, NA, NC>,
        Tr: TaskTrajectory<T>,
    {
        let time = settings.t0 + lit::<T>(index as f64) * settings.dt;
        let mut references = heapless::Vec::<crate::task::TaskReference<T>, NT>::new();
        for k in 0..tasks.len() {
            let r = trajectory
                .reference(k, time)
                .ok_or(NominalError::MissingReference { task: k })?;
            references
                .push(r)
                .map_err(|_| NominalError::MissingReference { task: k })?;
        }
        self.wbc
            .compute(model, tasks, &references, q, qd, &settings.wbc)
            .map_err(|error| NominalError::Wbc { index, error })?;
        stage.index = index;
        stage.time = time;
        stage.q = *q;
        stage.qd = *qd;
        stage.gamma = self.wbc.gamma;
        stage.constraint_force = self.wbc.constraint_force;
        for k in 0..NT {
            let (p, e) = match self.wbc.terms.get(k) {
                Some(t) if k < tasks.len() => (t.position, t.error),
                _ => (
                    SVector::from_element(lit(0.0)),
                    SVector::from_element(lit(0.0)),
                ),
            };
            stage.task_position[k] = p;
            stage.task_residual[k] = e;
        }
        model.loop_residual(q, &mut self.residual);
        stage.loop_residual = self.residual.norm();
        Ok(())
    }

    /// One nominal step: `q` (at sample `target − 1`) ← the IK solution for sample `target`.
    fn ik_step<R, Tr>(
        &mut self,
        model: &R,
        tasks: &TaskSet<T, NT>,
        trajectory: &Tr,
        settings: &NominalSettings<T>,
        target: usize,
        q: &mut SVector<T, NQ>,
    ) -> Result<(), NominalError>
    where
        R: RobotModel<NQ, NA, NC>,
        Tr: TaskTrajectory<T>,
    {
        let all_tasks = tasks.tasks().len();
        for (iterations, task_count) in [
            (settings.newton_iterations, all_tasks),
            (settings.top_task_iterations, all_tasks.min(1)),
        ] {
            for _ in 0..iterations {
                let largest =
                    self.ik_iteration(model, tasks, trajectory, settings, target, task_count, q)?;
                if largest < settings.step_tolerance {
                    break;
                }
            }
        }
        Ok(())
    }

    /// One IK iteration on the constraints and the first `task_count` tasks; returns
    /// `max |Δq|`.
    #[allow(clippy::too_many_arguments)]
    fn ik_iteration<R, Tr>(
        &mut self,
        model: &R,
        tasks: &TaskSet<T, NT>,
        trajectory: &Tr,
        settings: &NominalSettings<T>,
        target: usize,
        task_count: usize,
        q: &mut SVector<T, NQ>,
    ) -> Result<T, NominalError>
    where
        R: RobotModel<NQ, NA, NC>,
        Tr: TaskTrajectory<T>,
    {
        let (zero, one) = (lit::<T>(0.0), lit::<T>(1.0));
        let time = settings.t0 + lit::<T>(target as f64) * settings.dt;
        let qd_zero = SVector::<T, NQ>::from_element(zero);
        // Constraint first: Δq_0 = −J_c⁺ f_c, P_0 = I − J_c⁺ J_c.
        model.loop_residual(q, &mut self.residual);
        model.constraint_jacobian(q, &mut self.jc);
        self.jc.transpose_to(&mut self.jc_t);
        self.gram_c.gemm(one, &self.jc, &self.jc_t, zero);
        cholesky_in_place(&mut self.gram_c, settings.relative_tolerance)
            .map_err(|_| NominalError::ConstraintRankDeficient { index: target })?;
        self.jc_pinv_t.copy_from(&self.jc);
        cholesky_solve_in_place(&self.gram_c, &mut self.jc_pinv_t);
        self.step
            .gemv_tr(-one, &self.jc_pinv_t, &self.residual, zero);
        self.projector.fill_with_identity();
        self.projector.gemm_tr(-one, &self.jc_pinv_t, &self.jc, one);

        for (k, task) in tasks.tasks().iter().enumerate().take(task_count) {
            let reference = trajectory
                .reference(k, time)
                .ok_or(NominalError::MissingReference { task: k })?;
            model.frame_kinematics(task.frame, q, &qd_zero, &mut self.kinematics)?;
            task.select_kinematics(
                &self.kinematics,
                &mut self.task_position,
                &mut self.task_jacobian,
                &mut self.task_bias,
            );
            let dim = task.dim();
            self.error.copy_from(&reference.position);
            self.error -= self.task_position;
            self.error.gemv(-one, &self.task_jacobian, &self.step, one);
            for r in dim..D {
                self.error[r] = zero;
            }
            self.projected
                .gemm(one, &self.task_jacobian, &self.projector, zero);
            self.projected.transpose_to(&mut self.projected_t);
            self.gram
                .gemm(one, &self.projected, &self.projected_t, zero);
            let mut scale = zero;
            for r in 0..dim.min(D) {
                if self.gram[(r, r)] > scale {
                    scale = self.gram[(r, r)];
                }
            }
            if !is_positive(scale) {
                return Err(NominalError::TaskSingular {
                    index: target,
                    task: k,
                });
            }
            let damping = if k == 0 {
                settings.top_task_damping
            } else {
                settings.lower_task_damping
            };
            for r in 0..D {
                if r < dim {
                    self.gram[(r, r)] += damping * scale;
                } else {
                    self.gram[(r, r)] = scale;
                }
            }
            cholesky_in_place(&mut self.gram, settings.relative_tolerance).map_err(
                |_: FactorError| NominalError::TaskSingular {
                    index: target,
                    task: k,
                },
            )?;
            // (J̃⁺)ᵀ = S⁻¹ J̃; Δq_k = J̃⁺ e; P ← P − J̃⁺ J̃.
            self.pinv_t.copy_from(&self.projected);
            cholesky_solve_in_place(&self.gram, &mut self.pinv_t);
            self.step.gemv_tr(one, &self.pinv_t, &self.error, one);
            self.projector
                .gemm_tr(-one, &self.pinv_t, &self.projected, one);
        }
        *q += self.step;
        if !all_finite(q) {
            return Err(NominalError::NonFinite { index: target });
        }
        Ok(self
            .step
            .iter()
            .fold(zero, |m, v| if abs(*v) > m { abs(*v) } else { m }))
    }
}

fn check_settings<T: Real>(s: &NominalSettings<T>) -> Result<(), NominalError> {
    let zero = lit::<T>(0.0);
    let ok = s.dt > zero
        && crate::real::is_finite(s.dt)
        && s.newton_iterations >= 1
        && s.step_tolerance >= zero
        && s.top_task_damping >= zero
        && s.lower_task_damping >= zero
        && s.relative_tolerance >= zero;
    if ok {
        Ok(())
    } else {
        Err(NominalError::BadSettings)
    }
}

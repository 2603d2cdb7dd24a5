//! The safety layer between the sensors, the controller and the drives.
//!
//! A measured sample is checked before any controller uses it ([`Guard::check`]): finite, each
//! joint within its range plus [`SafetySettings::position_margin`], each velocity within
//! [`SafetySettings::velocity_factor`] times the model's limit, each joint's step since the last
//! accepted sample within what that velocity allows, not a repeat of the last accepted sample
//! while its velocity says the robot moved (a frozen sensor), and the loop-closure residual within
//! [`SafetySettings::loop_residual`]. The bounds come from the model
//! ([`RobotModel::POSITION_LIMITS`], [`RobotModel::VELOCITY_LIMITS`]); they are plausibility
//! bounds (is this a glitch?), not operating limits, so a fast but real motion passes.
//!
//! A rejected sample gets the **safe output**: the last torque the guard let through (zero before
//! the first), i.e. the command of the last good sample (the MPC plays its current plan's input
//! instead while the plan covers the sample: it was planned from good samples). A glitch lasts a sample or two, over
//! which a plan's torque changes little (the MPC holds each input for a period anyway); gravity
//! compensation at the last good state would need the constrained dynamics there and is not
//! defined by the actuated torques alone on an underactuated robot. More than
//! [`SafetySettings::max_consecutive_rejections`] rejections in a row is a sensor fault: the caller
//! must then act itself (brakes, torque off).
//!
//! Every torque the guard lets through ([`Guard::output`]) is clamped to the torque limits; a
//! non-finite one is replaced by the safe output. Both are counted ([`SafetyCounters`]).

use crate::model::RobotModel;
use crate::real::{abs, is_finite, is_nonnegative, is_positive, lit, Real};
use nalgebra::SVector;

/// Plausibility bounds of a measured sample, relative to the model's limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafetySettings<T> {
    /// How far past its range a joint may be measured (rad or m; default 0.5).
    pub position_margin: T,
    /// A velocity is implausible beyond this multiple of the joint's limit (default 10: the
    /// paper's WBC drives Scorpio's pitch joints to 7.7 times their URDF limit).
    pub velocity_factor: T,
    /// Largest loop-closure residual `‖f_c(q)‖` of a plausible sample (m; default 0.01).
    pub loop_residual: T,
    /// Rejections in a row ridden through on the safe output before the step reports a sensor
    /// fault (default 10).
    pub max_consecutive_rejections: u32,
}

impl<T: Real> Default for SafetySettings<T> {
    fn default() -> Self {
        Self {
            position_margin: lit(0.5),
            velocity_factor: lit(10.0),
            loop_residual: lit(0.01),
            max_consecutive_rejections: 10,
        }
    }
}

impl<T: Real> SafetySettings<T> {
    /// The first setting that is out of range, by name.
    pub fn check(&self) -> Result<(), &'static str> {
        if !is_nonnegative(self.position_margin) {
            return Err("safety.position_margin");
        }
        if !is_positive(self.velocity_factor) {
            return Err("safety.velocity_factor");
        }
        if !is_positive(self.loop_residual) {
            return Err("safety.loop_residual");
        }
        Ok(())
    }
}

/// Why a measured sample was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum SampleError {
    /// Entry `index` of `[q; q̇]` is NaN or infinite.
    NonFinite {
        /// Index into `[q; q̇]`.
        index: usize,
    },
    /// Joint `joint` is outside its range plus the margin.
    Position {
        /// Index into `q`.
        joint: usize,
    },
    /// Joint `joint`'s velocity is beyond the plausible bound.
    Velocity {
        /// Index into `q`.
        joint: usize,
    },
    /// Joint `joint` moved farther since the last accepted sample than its velocity bound allows.
    Step {
        /// Index into `q`.
        joint: usize,
    },
    /// The sample repeats the last accepted one exactly while its own velocity says the robot
    /// moved (a frozen sensor).
    Stale,
    /// The loop-closure residual is beyond its bound.
    LoopResidual,
    /// No sample arrived for this period.
    Missing,
}

/// What the guard counted since the last [`Guard::reset`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct SafetyCounters {
    /// Samples rejected (missing ones included).
    pub rejected_samples: u32,
    /// Torques clamped to their limits.
    pub saturated_torques: u32,
    /// Non-finite torques replaced by the safe output.
    pub non_finite_torques: u32,
    /// Rejections in a row, now.
    pub consecutive_rejections: u32,
}

/// The sample check and the torque gate of one controller (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Guard<T, const NQ: usize, const NA: usize> {
    last_q: SVector<T, NQ>,
    has_last: bool,
    periods_since_last: u32,
    last_torque: SVector<T, NA>,
    /// What was counted.
    pub counters: SafetyCounters,
}

impl<T: Real, const NQ: usize, const NA: usize> Default for Guard<T, NQ, NA> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real, const NQ: usize, const NA: usize> Guard<T, NQ, NA> {
    /// No sample accepted yet, safe output zero.
    pub fn new() -> Self {
        Self {
            last_q: SVector::from_element(lit(0.0)),
            has_last: false,
            periods_since_last: 0,
            last_torque: SVector::from_element(lit(0.0)),
            counters: SafetyCounters::default(),
        }
    }

    /// Forgets the last sample and torque and the counters (a new run).
    pub fn reset(&mut self) {
        *self = Self::new();
    }

    /// The torque for a period whose sample was rejected or missing: the last one let through.
    pub fn safe_output(&self) -> SVector<T, NA> {
        self.last_torque
    }

    /// Checks the sample `(q, q̇)` of a period `dt` after the previous one; counts a rejection.
    /// An accepted sample becomes the reference of the next step check. Not inlined: in a
    /// controller's step its locals would sit under the plan that follows (the firmware's peak
    /// stack, `reports/firmware.md`).
    #[inline(never)]
    pub fn check<M: RobotModel<NQ, NA, NC>, const NC: usize>(
        &mut self,
        model: &M,
        settings: &SafetySettings<T>,
        dt: T,
        q: &SVector<T, NQ>,
        qd: &SVector<T, NQ>,
    ) -> Result<(), SampleError> {
        self.periods_since_last = self.periods_since_last.saturating_add(1);
        let verdict = self.judge(model, settings, dt, q, qd);
        match verdict {
            Ok(()) => {
                self.last_q = *q;
                self.has_last = true;
                self.periods_since_last = 0;
                self.counters.consecutive_rejections = 0;
            }
            Err(_) => self.reject(),
        }
        verdict
    }

    /// Counts a period without a usable sample.
    pub fn reject(&mut self) {
        self.counters.rejected_samples = self.counters.rejected_samples.saturating_add(1);
        self.counters.consecutive_rejections =
            self.counters.consecutive_rejections.saturating_add(1);
    }

    /// Whether the rejections in a row exceed the settings' allowance (a sensor fault).
    pub fn faulted(&self, settings: &SafetySettings<T>) -> bool {
        self.counters.consecutive_rejections > settings.max_consecutive_rejections
    }

    fn judge<M: RobotModel<NQ, NA, NC>, const NC: usize>(
        &self,
        model: &M,
        settings: &SafetySettings<T>,
        dt: T,
        q: &SVector<T, NQ>,
        qd: &SVector<T, NQ>,
    ) -> Result<(), SampleError> {
        for j in 0..NQ {
            if !is_finite(q[j]) {
                return Err(SampleError::NonFinite { index: j });
            }
            if !is_finite(qd[j]) {
                return Err(SampleError::NonFinite { index: NQ + j });
            }
        }
        let periods = lit::<T>(self.periods_since_last as f64);
        for j in 0..NQ {
            let [lower, upper] = M::POSITION_LIMITS[j];
            let margin = settings.position_margin;
            // Limits are f64 constants; an infinite one never rejects.
            if q[j] < lit::<T>(lower) - margin || q[j] > lit::<T>(upper) + margin {
                return Err(SampleError::Position { joint: j });
            }
            let limit = M::VELOCITY_LIMITS[j];
            if limit.is_finite() {
                let bound = settings.velocity_factor * lit::<T>(limit);
                if abs(qd[j]) > bound {
                    return Err(SampleError::Velocity { joint: j });
                }
                if self.has_last && abs(q[j] - self.last_q[j]) > bound * dt * periods {
                    return Err(SampleError::Step { joint: j });
                }
            }
        }
        if self.has_last && *q == self.last_q {
            // A real joint moving at q̇ changes q by about q̇ Δt every period.
            let moving = (0..NQ).any(|j| abs(qd[j]) * dt * periods > lit(1e-9));
            if moving {
                return Err(SampleError::Stale);
            }
        }
        if NC > 0 {
            let mut residual = SVector::<T, NC>::from_element(lit(0.0));
            model.loop_residual(q, &mut residual);
            let norm = residual.norm();
            // Within the bound, and not NaN.
            let within = matches!(
                norm.partial_cmp(&settings.loop_residual),
                Some(core::cmp::Ordering::Less | core::cmp::Ordering::Equal)
            );
            if !within {
                return Err(SampleError::LoopResidual);
            }
        }
        Ok(())
    }

    /// The torque to send for `torque`: clamped to `limit` (each entry `|Γ_j| ≤ limit_j`; none
    /// when `None`), the safe output instead if it is not finite; remembered as the next safe
    /// output.
    pub fn output(
        &mut self,
        torque: &SVector<T, NA>,
        limit: Option<&SVector<T, NA>>,
    ) -> SVector<T, NA> {
        if !torque.iter().all(|v| is_finite(*v)) {
            self.counters.non_finite_torques = self.counters.non_finite_torques.saturating_add(1);
            return self.last_torque;
        }
        let mut out = *torque;
        if let Some(limit) = limit {
            if saturate(&mut out, limit) {
                self.counters.saturated_torques = self.counters.saturated_torques.saturating_add(1);
            }
        }
        self.last_torque = out;
        out
    }
}

/// Clamps each `torque[j]` to `[−limit[j], limit[j]]`; true if any entry changed.
pub fn saturate<T: Real, const NA: usize>(
    torque: &mut SVector<T, NA>,
    limit: &SVector<T, NA>,
) -> bool {
    let mut clamped = false;
    for j in 0..NA {
        let l = limit[j];
        if torque[j] > l {
            torque[j] = l;
            clamped = true;
        } else if torque[j] < -l {
            torque[j] = -l;
            clamped = true;
        }
    }
    clamped
}

//! The hierarchical WBC of the paper's §II as a [`Controller`] of the shared runner, behind the
//! same safety layer as the MPC (`hmpc_core::safety`): a sample is checked before use, every
//! torque is clamped to the scenario's limits, a rejected sample gets the last good command.

use crate::run::Controller;
use crate::scenario::Scenario;
use hmpc_core::model::RobotModel;
use hmpc_core::safety::{Guard, SafetyCounters};
use hmpc_core::task::{TaskReference, TaskTrajectory};
use hmpc_core::wbc::{Wbc, WbcSettings};
use nalgebra::SVector;

/// The WBC with its settings, for any robot.
#[derive(Clone, Debug, Default)]
pub struct WbcController<const NQ: usize, const NA: usize, const NC: usize, const K: usize> {
    wbc: Wbc<f64, NQ, NA, NC, K>,
    guard: Guard<f64, NQ, NA>,
    /// WBC settings.
    pub settings: WbcSettings<f64>,
}

impl<const NQ: usize, const NA: usize, const NC: usize, const K: usize>
    WbcController<NQ, NA, NC, K>
{
    /// A WBC with default settings (exact top task, lower tasks damped).
    pub fn new() -> Self {
        Self {
            wbc: Wbc::new(),
            guard: Guard::new(),
            settings: WbcSettings::default(),
        }
    }
}

impl<R, const NQ: usize, const NA: usize, const NC: usize, const K: usize>
    Controller<R, NQ, NA, NC, K> for WbcController<NQ, NA, NC, K>
where
    R: RobotModel<NQ, NA, NC>,
{
    fn name(&self) -> &str {
        "wbc"
    }

    fn reset(&mut self, scenario: &Scenario<R, NQ, NA, NC, K>) -> Result<(), String> {
        self.guard.reset();
        if let Some(limit) = scenario.mpc.torque_limit {
            self.wbc.torque_limit = limit;
        }
        Ok(())
    }

    fn command(
        &mut self,
        scenario: &Scenario<R, NQ, NA, NC, K>,
        _step: usize,
        t: f64,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) -> Result<SVector<f64, NA>, String> {
        let safety = &scenario.mpc.safety;
        if let Err(reason) = self
            .guard
            .check(&scenario.model, safety, scenario.dt, q, qd)
        {
            if self.guard.faulted(safety) {
                return Err(format!("sensor fault at t = {t:.3} s: {reason:?}"));
            }
            return Ok(self.guard.safe_output());
        }
        let mut refs = [TaskReference::at_rest(SVector::zeros()); K];
        for (k, r) in refs.iter_mut().enumerate() {
            *r = scenario
                .trajectory
                .reference(k, t)
                .ok_or_else(|| format!("no reference for task {k}"))?;
        }
        let torque = self
            .wbc
            .compute(
                &scenario.model,
                &scenario.tasks,
                &refs,
                q,
                qd,
                &self.settings,
            )
            .copied()
            .map_err(|e| format!("WBC failed at t = {t:.3} s: {e:?}"))?;
        Ok(self
            .guard
            .output(&torque, scenario.mpc.torque_limit.as_ref()))
    }

    fn missing_sample(
        &mut self,
        scenario: &Scenario<R, NQ, NA, NC, K>,
        _step: usize,
        t: f64,
    ) -> Result<SVector<f64, NA>, String> {
        self.guard.reject();
        if self.guard.faulted(&scenario.mpc.safety) {
            return Err(format!("sensor fault at t = {t:.3} s: samples missing"));
        }
        Ok(self.guard.safe_output())
    }

    fn safety(&self) -> SafetyCounters {
        self.guard.counters
    }
}

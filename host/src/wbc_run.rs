//! The hierarchical WBC of the paper's §II as a [`Controller`] of the shared runner.

use crate::run::Controller;
use crate::scenario::Scenario;
use hmpc_core::model::RobotModel;
use hmpc_core::task::{TaskReference, TaskTrajectory};
use hmpc_core::wbc::{Wbc, WbcSettings};
use nalgebra::SVector;

/// The WBC with its settings, for any robot.
#[derive(Clone, Debug, Default)]
pub struct WbcController<const NQ: usize, const NA: usize, const NC: usize, const K: usize> {
    wbc: Wbc<f64, NQ, NA, NC, K>,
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

    fn reset(&mut self, _scenario: &Scenario<R, NQ, NA, NC, K>) -> Result<(), String> {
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
        let mut refs = [TaskReference::at_rest(SVector::zeros()); K];
        for (k, r) in refs.iter_mut().enumerate() {
            *r = scenario
                .trajectory
                .reference(k, t)
                .ok_or_else(|| format!("no reference for task {k}"))?;
        }
        self.wbc
            .compute(
                &scenario.model,
                &scenario.tasks,
                &refs,
                q,
                qd,
                &self.settings,
            )
            .copied()
            .map_err(|e| format!("WBC failed at t = {t:.3} s: {e:?}"))
    }
}

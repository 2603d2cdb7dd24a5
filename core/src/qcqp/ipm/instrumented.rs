//! A KKT system for the interior point's unit tests: the dense one, with what each call saw
//! recorded and faults to inject.

use super::super::cones::Scaling;
use super::super::kkt::{DenseKkt, KktSystem};
use super::super::problem::Constraints;
use super::super::settings::Settings;
use core::ops::RangeInclusive;

/// Faults to inject: each factorisation reports `extra` regularised pivots more than it
/// replaced, and the corrector's solve (the third) with each factorisation numbered in
/// `perturb_at` (the starting point's is number 1; `None`: none) adds `perturb[0]` to each
/// entry of `dx` and `perturb[1]` to each of `dz`.
pub(super) struct Faults {
    pub extra: usize,
    pub perturb_at: Option<RangeInclusive<usize>>,
    pub perturb: [f64; 2],
}

impl Faults {
    /// No fault: the dense system as it is.
    pub const NONE: Faults = Faults {
        extra: 0,
        perturb_at: None,
        perturb: [0.0; 2],
    };
}

/// [`DenseKkt`] with [`Faults`], counting its factorisations and the pivots they replaced, and
/// recording the refinement budget of the first four solves after the last factorisation.
pub(super) struct Instrumented<'a> {
    pub inner: DenseKkt<'a, f64>,
    pub faults: Faults,
    pub factors: usize,
    pub replaced: usize,
    pub solves_since_factor: usize,
    pub budgets: [usize; 4],
}

impl<'a> Instrumented<'a> {
    pub fn new(inner: DenseKkt<'a, f64>, faults: Faults) -> Self {
        Self {
            inner,
            faults,
            factors: 0,
            replaced: 0,
            solves_since_factor: 0,
            budgets: [0; 4],
        }
    }
}

impl KktSystem<f64> for Instrumented<'_> {
    fn factor(
        &mut self,
        p: &mut [f64],
        con: &Constraints<'_, f64>,
        scaling: &Scaling<'_, f64>,
        settings: &Settings<f64>,
    ) -> Option<usize> {
        self.factors += 1;
        self.solves_since_factor = 0;
        let replaced = self.inner.factor(p, con, scaling, settings)?;
        self.replaced += replaced;
        Some(replaced + self.faults.extra)
    }

    fn solve(
        &mut self,
        p: &[f64],
        con: &Constraints<'_, f64>,
        scaling: &Scaling<'_, f64>,
        settings: &Settings<f64>,
        rx: &[f64],
        rz: &[f64],
        dx: &mut [f64],
        dz: &mut [f64],
    ) {
        if let Some(budget) = self.budgets.get_mut(self.solves_since_factor) {
            *budget = settings.refine_steps;
        }
        self.solves_since_factor += 1;
        self.inner.solve(p, con, scaling, settings, rx, rz, dx, dz);
        let perturbed = self.faults.perturb_at.as_ref();
        if perturbed.is_some_and(|at| at.contains(&self.factors)) && self.solves_since_factor == 3 {
            for v in dx.iter_mut() {
                *v += self.faults.perturb[0];
            }
            for v in dz.iter_mut() {
                *v += self.faults.perturb[1];
            }
        }
    }
}

//! Solver settings with documented defaults and a builder.

use nalgebra::RealField;

use super::DataError;

/// Solver settings. Build with [`Settings::default`] and the `with_*` methods.
///
/// Defaults depend on the precision of `T` (chosen from `T::default_epsilon()`):
///
/// | setting | f64 | f32 |
/// | --- | --- | --- |
/// | `max_iter` | 50 | 50 |
/// | `tol_primal_abs`, `tol_primal_rel` | 1e-8 | 1e-5 |
/// | `tol_dual_abs`, `tol_dual_rel` | 1e-8 | 1e-5 |
/// | `tol_gap_abs`, `tol_gap_rel` | 1e-8 | 1e-5 |
/// | `tol_infeasible_abs`, `tol_infeasible_rel` | 1e-8 | 1e-4 |
/// | `reduced_tol` (for `AlmostSolved`) | 5e-5 | 1e-3 |
/// | `static_reg` | 1e-12 | 1e-6 |
/// | `dynamic_reg_threshold`, `dynamic_reg` | 1e-13, 1e-8 | 1e-6, 1e-5 |
/// | `refine_steps` | 3 | 8 |
/// | `refine_steps_predictor` | 0 | 8 |
/// | `refine_tolerance` | 1e-11 | 10 ε (1.2e-6) |
/// | `step_fraction` | 0.99 | 0.99 |
/// | `polish` | true | true |
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings<T> {
    /// Maximum number of interior-point iterations.
    pub max_iter: usize,
    /// Absolute tolerance on the primal residual `‖A_c x + s − b_c‖∞`.
    pub tol_primal_abs: T,
    /// Relative tolerance on the primal residual (times `max(‖b_c‖∞, ‖A_c x‖∞, ‖s‖∞)`).
    pub tol_primal_rel: T,
    /// Absolute tolerance on the dual residual `‖P x + A_cᵀ z + q‖∞`.
    pub tol_dual_abs: T,
    /// Relative tolerance on the dual residual (times `max(‖q‖∞, ‖P x‖∞, ‖A_cᵀ z‖∞)`).
    pub tol_dual_rel: T,
    /// Absolute tolerance on the duality gap `|primal objective − dual objective|`.
    pub tol_gap_abs: T,
    /// Relative tolerance on the gap (times `min(|primal objective|, |dual objective|)`).
    pub tol_gap_rel: T,
    /// Absolute threshold for infeasibility certificates (`−bᵀz / ‖z‖∞` resp. `−qᵀx / ‖x‖∞`).
    pub tol_infeasible_abs: T,
    /// Relative tolerance of a certificate (`‖A_cᵀ z‖∞ ≤ tol · (−bᵀz)`, similarly for rays).
    pub tol_infeasible_rel: T,
    /// Tolerance used in place of all the `tol_*` above to report `AlmostSolved`
    /// (and loose certificates) when the iteration stops early.
    pub reduced_tol: T,
    /// Static regularisation added to the primal block and subtracted from the equality block
    /// of the KKT matrix (scaled by `max(1, max diag)`); iterative refinement removes its bias.
    pub static_reg: T,
    /// A Cholesky pivot at or below this fraction of its diagonal entry is replaced.
    pub dynamic_reg_threshold: T,
    /// A replaced pivot becomes this times `max(|diagonal entry|, 1)`.
    pub dynamic_reg: T,
    /// Maximum iterative-refinement steps per KKT solve.
    pub refine_steps: usize,
    /// Maximum iterative-refinement steps for the predictor (affine) direction, which only
    /// sets the centring and the corrector's second-order term (capped by `refine_steps`).
    pub refine_steps_predictor: usize,
    /// Refinement stops once the KKT residual is at most this times `1 + ‖rhs‖∞`.
    pub refine_tolerance: T,
    /// Fraction of the distance to the cone boundary a step may go.
    pub step_fraction: T,
    /// Polish a solved or almost solved point on its active set (a few Newton steps on the
    /// KKT system with the active constraints as equalities), kept only if it lowers the KKT
    /// error. Costs about one factorisation per Newton step. Needs the crate feature `polish`
    /// (on by default); without it the setting is ignored.
    pub polish: bool,
    /// Try the active-set method before the interior-point iteration: from the primal point
    /// of a warm start (zeros for a cold one) with no inequality in the working set and the
    /// variables that sit on a bound fixed there, Newton steps on the KKT system of the
    /// working set, adding violated constraints and dropping wrong-signed multipliers one at a
    /// time (at most 8 corrections). Its point is returned (`Info::active_set`, zero
    /// interior-point iterations) only if it meets the `Solved` tolerances; otherwise the
    /// interior-point iteration runs from the given start as without it. Pays when few
    /// constraints are active, as in the MPC's re-plans; costs a factorisation or more per
    /// solve where many are. Needs the crate feature `polish`; without it, ignored.
    pub active_set: bool,
}

fn c<T: RealField + Copy>(v: f64) -> T {
    nalgebra::convert(v)
}

/// True when `T` has double precision (machine epsilon below 1e-10): the precision whose
/// column of the defaults table [`Settings::default`] picks.
pub fn is_double_precision<T: RealField + Copy>() -> bool {
    T::default_epsilon() < c(1e-10)
}

impl<T: RealField + Copy> Default for Settings<T> {
    fn default() -> Self {
        let double = is_double_precision::<T>();
        let pick =
            |f64_value: f64, f32_value: f64| c::<T>(if double { f64_value } else { f32_value });
        let tol = pick(1e-8, 1e-5);
        Settings {
            max_iter: 50,
            tol_primal_abs: tol,
            tol_primal_rel: tol,
            tol_dual_abs: tol,
            tol_dual_rel: tol,
            tol_gap_abs: tol,
            tol_gap_rel: tol,
            tol_infeasible_abs: pick(1e-8, 1e-4),
            tol_infeasible_rel: pick(1e-8, 1e-4),
            reduced_tol: pick(5e-5, 1e-3),
            static_reg: pick(1e-12, 1e-6),
            dynamic_reg_threshold: pick(1e-13, 1e-6),
            dynamic_reg: pick(1e-8, 1e-5),
            refine_steps: if double { 3 } else { 8 },
            refine_steps_predictor: if double { 0 } else { 8 },
            refine_tolerance: if double {
                c(1e-11)
            } else {
                T::default_epsilon() * c(10.0)
            },
            step_fraction: c(0.99),
            polish: true,
            active_set: false,
        }
    }
}

impl<T: RealField + Copy> Settings<T> {
    /// Sets `max_iter`.
    pub fn with_max_iter(mut self, max_iter: usize) -> Self {
        self.max_iter = max_iter;
        self
    }
    /// Sets all six feasibility and gap tolerances (absolute and relative) to `tol`.
    pub fn with_tolerance(mut self, tol: T) -> Self {
        self.tol_primal_abs = tol;
        self.tol_primal_rel = tol;
        self.tol_dual_abs = tol;
        self.tol_dual_rel = tol;
        self.tol_gap_abs = tol;
        self.tol_gap_rel = tol;
        self
    }
    /// Sets the primal residual tolerances.
    pub fn with_primal_tolerance(mut self, abs: T, rel: T) -> Self {
        self.tol_primal_abs = abs;
        self.tol_primal_rel = rel;
        self
    }
    /// Sets the dual residual tolerances.
    pub fn with_dual_tolerance(mut self, abs: T, rel: T) -> Self {
        self.tol_dual_abs = abs;
        self.tol_dual_rel = rel;
        self
    }
    /// Sets the gap tolerances.
    pub fn with_gap_tolerance(mut self, abs: T, rel: T) -> Self {
        self.tol_gap_abs = abs;
        self.tol_gap_rel = rel;
        self
    }
    /// Sets the infeasibility certificate tolerances.
    pub fn with_infeasible_tolerance(mut self, abs: T, rel: T) -> Self {
        self.tol_infeasible_abs = abs;
        self.tol_infeasible_rel = rel;
        self
    }
    /// Sets the tolerance for `AlmostSolved`.
    pub fn with_reduced_tolerance(mut self, tol: T) -> Self {
        self.reduced_tol = tol;
        self
    }
    /// Sets the static regularisation.
    pub fn with_static_reg(mut self, reg: T) -> Self {
        self.static_reg = reg;
        self
    }
    /// Sets the dynamic regularisation threshold and replacement value.
    pub fn with_dynamic_reg(mut self, threshold: T, value: T) -> Self {
        self.dynamic_reg_threshold = threshold;
        self.dynamic_reg = value;
        self
    }
    /// Sets the maximum number of iterative-refinement steps.
    pub fn with_refine_steps(mut self, steps: usize) -> Self {
        self.refine_steps = steps;
        self
    }
    /// Sets the maximum refinement steps of the predictor direction.
    pub fn with_refine_steps_predictor(mut self, steps: usize) -> Self {
        self.refine_steps_predictor = steps;
        self
    }
    /// Sets the refinement tolerance (relative to `1 + ‖rhs‖∞`).
    pub fn with_refine_tolerance(mut self, tol: T) -> Self {
        self.refine_tolerance = tol;
        self
    }
    /// Turns the active-set method before the interior-point iteration on or off.
    pub fn with_active_set(mut self, active_set: bool) -> Self {
        self.active_set = active_set;
        self
    }
    /// Turns the active-set polish on or off.
    pub fn with_polish(mut self, polish: bool) -> Self {
        self.polish = polish;
        self
    }
    /// Sets the step fraction (in `(0, 1)`).
    pub fn with_step_fraction(mut self, fraction: T) -> Self {
        self.step_fraction = fraction;
        self
    }

    /// Checks that every setting lies in its range: the tolerances and regularisations finite
    /// and `≥ 0`, the step fraction in `(0, 1)`. [`solve`](super::solve) calls it before
    /// anything else, so a bad setting is an error that names it rather than a solve that
    /// misbehaves: a NaN or infinite tolerance would accept any point or none, a negative
    /// regularisation would make the KKT matrix indefinite, and a step fraction of 0 (no
    /// progress) or ≥ 1 (an iterate on or past the cone's boundary) breaks the interior point.
    pub fn check(&self) -> Result<(), DataError> {
        let non_negative = [
            ("tol_primal_abs", self.tol_primal_abs),
            ("tol_primal_rel", self.tol_primal_rel),
            ("tol_dual_abs", self.tol_dual_abs),
            ("tol_dual_rel", self.tol_dual_rel),
            ("tol_gap_abs", self.tol_gap_abs),
            ("tol_gap_rel", self.tol_gap_rel),
            ("tol_infeasible_abs", self.tol_infeasible_abs),
            ("tol_infeasible_rel", self.tol_infeasible_rel),
            ("reduced_tol", self.reduced_tol),
            ("static_reg", self.static_reg),
            ("dynamic_reg_threshold", self.dynamic_reg_threshold),
            ("dynamic_reg", self.dynamic_reg),
            ("refine_tolerance", self.refine_tolerance),
        ];
        for (field, value) in non_negative {
            if !(value.is_finite() && value >= T::zero()) {
                return Err(DataError::Setting {
                    field,
                    range: "finite and ≥ 0",
                });
            }
        }
        if !(self.step_fraction > T::zero() && self.step_fraction < T::one()) {
            return Err(DataError::Setting {
                field: "step_fraction",
                range: "in (0, 1)",
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each builder sets exactly its fields: applied to settings that differ from the default in
    /// every field, it must give those settings with only its fields replaced (so a builder
    /// that started again from the default, or set a neighbour's field, fails).
    #[test]
    fn each_builder_sets_exactly_its_fields() {
        let d = Settings::<f64>::default();
        let base = Settings {
            max_iter: 7,
            tol_primal_abs: 1.0,
            tol_primal_rel: 2.0,
            tol_dual_abs: 3.0,
            tol_dual_rel: 4.0,
            tol_gap_abs: 5.0,
            tol_gap_rel: 6.0,
            tol_infeasible_abs: 7.0,
            tol_infeasible_rel: 8.0,
            reduced_tol: 9.0,
            static_reg: 10.0,
            dynamic_reg_threshold: 11.0,
            dynamic_reg: 12.0,
            refine_steps: 13,
            refine_steps_predictor: 14,
            refine_tolerance: 15.0,
            step_fraction: 0.5,
            polish: !d.polish,
            active_set: !d.active_set,
        };
        let cases: [(&str, Settings<f64>, Settings<f64>); 15] = [
            (
                "max_iter",
                base.with_max_iter(99),
                Settings {
                    max_iter: 99,
                    ..base
                },
            ),
            (
                "tolerance",
                base.with_tolerance(0.25),
                Settings {
                    tol_primal_abs: 0.25,
                    tol_primal_rel: 0.25,
                    tol_dual_abs: 0.25,
                    tol_dual_rel: 0.25,
                    tol_gap_abs: 0.25,
                    tol_gap_rel: 0.25,
                    ..base
                },
            ),
            (
                "primal_tolerance",
                base.with_primal_tolerance(0.25, 0.75),
                Settings {
                    tol_primal_abs: 0.25,
                    tol_primal_rel: 0.75,
                    ..base
                },
            ),
            (
                "dual_tolerance",
                base.with_dual_tolerance(0.25, 0.75),
                Settings {
                    tol_dual_abs: 0.25,
                    tol_dual_rel: 0.75,
                    ..base
                },
            ),
            (
                "gap_tolerance",
                base.with_gap_tolerance(0.25, 0.75),
                Settings {
                    tol_gap_abs: 0.25,
                    tol_gap_rel: 0.75,
                    ..base
                },
            ),
            (
                "infeasible_tolerance",
                base.with_infeasible_tolerance(0.25, 0.75),
                Settings {
                    tol_infeasible_abs: 0.25,
                    tol_infeasible_rel: 0.75,
                    ..base
                },
            ),
            (
                "reduced_tolerance",
                base.with_reduced_tolerance(0.25),
                Settings {
                    reduced_tol: 0.25,
                    ..base
                },
            ),
            (
                "static_reg",
                base.with_static_reg(0.25),
                Settings {
                    static_reg: 0.25,
                    ..base
                },
            ),
            (
                "dynamic_reg",
                base.with_dynamic_reg(0.25, 0.75),
                Settings {
                    dynamic_reg_threshold: 0.25,
                    dynamic_reg: 0.75,
                    ..base
                },
            ),
            (
                "refine_steps",
                base.with_refine_steps(1),
                Settings {
                    refine_steps: 1,
                    ..base
                },
            ),
            (
                "refine_steps_predictor",
                base.with_refine_steps_predictor(1),
                Settings {
                    refine_steps_predictor: 1,
                    ..base
                },
            ),
            (
                "refine_tolerance",
                base.with_refine_tolerance(0.25),
                Settings {
                    refine_tolerance: 0.25,
                    ..base
                },
            ),
            (
                "active_set",
                base.with_active_set(d.active_set),
                Settings {
                    active_set: d.active_set,
                    ..base
                },
            ),
            (
                "polish",
                base.with_polish(d.polish),
                Settings {
                    polish: d.polish,
                    ..base
                },
            ),
            (
                "step_fraction",
                base.with_step_fraction(0.25),
                Settings {
                    step_fraction: 0.25,
                    ..base
                },
            ),
        ];
        for (name, built, expected) in cases {
            assert_eq!(built, expected, "with_{name}");
        }
    }

    /// The defaults pass the check in both precisions; a tolerance or regularisation of 0 is
    /// in range, a negative, NaN or infinite one is not and is named, and so is a step
    /// fraction outside `(0, 1)`.
    #[test]
    fn check_names_the_setting_out_of_range() {
        assert_eq!(Settings::<f64>::default().check(), Ok(()));
        assert_eq!(Settings::<f32>::default().check(), Ok(()));
        let d = Settings::<f64>::default();
        type Field = fn(&mut Settings<f64>) -> &mut f64;
        let fields: [(&str, Field); 13] = [
            ("tol_primal_abs", |s| &mut s.tol_primal_abs),
            ("tol_primal_rel", |s| &mut s.tol_primal_rel),
            ("tol_dual_abs", |s| &mut s.tol_dual_abs),
            ("tol_dual_rel", |s| &mut s.tol_dual_rel),
            ("tol_gap_abs", |s| &mut s.tol_gap_abs),
            ("tol_gap_rel", |s| &mut s.tol_gap_rel),
            ("tol_infeasible_abs", |s| &mut s.tol_infeasible_abs),
            ("tol_infeasible_rel", |s| &mut s.tol_infeasible_rel),
            ("reduced_tol", |s| &mut s.reduced_tol),
            ("static_reg", |s| &mut s.static_reg),
            ("dynamic_reg_threshold", |s| &mut s.dynamic_reg_threshold),
            ("dynamic_reg", |s| &mut s.dynamic_reg),
            ("refine_tolerance", |s| &mut s.refine_tolerance),
        ];
        for (name, field) in fields {
            for (value, ok) in [
                (0.0, true),
                (2.5, true),
                (-1e-12, false),
                (f64::NAN, false),
                (f64::INFINITY, false),
            ] {
                let mut s = d;
                *field(&mut s) = value;
                let expected = if ok {
                    Ok(())
                } else {
                    Err(DataError::Setting {
                        field: name,
                        range: "finite and ≥ 0",
                    })
                };
                assert_eq!(s.check(), expected, "{name} = {value}");
            }
        }
        for (value, ok) in [
            (0.5, true),
            (1.0 - 1e-12, true),
            (1e-12, true),
            (0.0, false),
            (1.0, false),
            (1.5, false),
            (-0.5, false),
            (f64::NAN, false),
        ] {
            let expected = if ok {
                Ok(())
            } else {
                Err(DataError::Setting {
                    field: "step_fraction",
                    range: "in (0, 1)",
                })
            };
            assert_eq!(d.with_step_fraction(value).check(), expected, "{value}");
        }
    }

    /// The defaults' precision test: f64 takes the double-precision column, f32 the single one.
    /// (`<` and `<=` against 1e-10 are the same test for every real type: no epsilon is 1e-10.)
    #[test]
    fn f64_is_double_precision_and_f32_is_not() {
        assert!(is_double_precision::<f64>());
        assert!(!is_double_precision::<f32>());
        assert_eq!(Settings::<f64>::default().refine_steps, 3);
        assert_eq!(Settings::<f32>::default().refine_steps, 8);
    }
}

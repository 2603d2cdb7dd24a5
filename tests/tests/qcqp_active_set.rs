//! The active-set method tried before the interior point (`Settings::active_set`): it agrees
//! with Clarabel on every random shape, finds hand-solved active constraints, and hands a
//! problem whose working set does not settle to the interior point, which still solves it.

use hmpc::clarabel_ref::{reference_settings, solve_clarabel};
use hmpc::qcqp::random::{feasible, Rng};
use hmpc::qcqp::{QcqpProblem, QcqpResult};
use hmpc_core::qcqp::{Settings, Start, Status};

use crate::common;
use common::{x_error, SHAPES};

/// Over 20 random problems per shape: how many the active-set method finished, and the worst
/// x error against Clarabel (where Clarabel reports `solved`).
fn agreement<T: nalgebra::RealField + Copy>(settings: Settings<T>) -> (usize, usize, f64) {
    let (mut cases, mut by_active_set, mut worst) = (0, 0, 0.0f64);
    for shape in SHAPES {
        for seed in 0..20u64 {
            let problem = feasible(shape, &mut Rng::new(seed * 104_729 + 7));
            let ours = problem.solve_hmpc::<T>(&settings).unwrap();
            assert_eq!(ours.status, Status::Solved, "{shape:?} seed {seed}");
            assert_eq!(ours.active_set, ours.iterations == 0);
            let reference = solve_clarabel(&problem, reference_settings(1e-12)).unwrap();
            if reference.status == Status::Solved {
                worst = worst.max(x_error(&ours, &reference.x));
            }
            if ours.active_set {
                let tolerance =
                    nalgebra::try_convert::<T, f64>(settings.reduced_tol).unwrap_or(0.0);
                check_reported_duality(&ours, &reference, tolerance, shape, seed);
            }
            cases += 1;
            by_active_set += usize::from(ours.active_set);
        }
    }
    (cases, by_active_set, worst)
}

/// What the active set reports of duality: the dual objective `objective − |zᵀs|`, so never
/// above the primal one (rounding keeps that order), and equal to Clarabel's within the
/// reduced tolerance, relative to the objective.
fn check_reported_duality(
    ours: &QcqpResult,
    reference: &QcqpResult,
    tolerance: f64,
    shape: impl std::fmt::Debug,
    seed: u64,
) {
    let case = format!("{shape:?} seed {seed}");
    assert!(ours.gap >= 0.0, "{case}: gap {}", ours.gap);
    assert!(
        ours.dual_objective <= ours.objective,
        "{case}: dual objective {} above the primal {}",
        ours.dual_objective,
        ours.objective
    );
    if reference.status == Status::Solved {
        let scale = 1.0 + reference.objective.abs();
        let off = (ours.dual_objective - reference.dual_objective).abs() / scale;
        assert!(off <= tolerance, "{case}: dual objective off by {off:e}");
    }
}

#[test]
fn active_set_first_agrees_with_clarabel_on_every_shape_f64() {
    let (cases, by_active_set, worst) = agreement(Settings::<f64>::default().with_active_set(true));
    println!(
        "f64: {by_active_set} of {cases} finished by the active set, worst x error {worst:.1e}"
    );
    assert!(worst <= 1e-6, "worst {worst:e}");
    // Both paths are exercised: the random shapes have from none to many active constraints.
    assert!(by_active_set > 0 && by_active_set < cases);
}

#[test]
fn active_set_first_agrees_with_clarabel_on_every_shape_f32() {
    let (cases, by_active_set, worst) = agreement(Settings::<f32>::default().with_active_set(true));
    println!(
        "f32: {by_active_set} of {cases} finished by the active set, worst x error {worst:.1e}"
    );
    assert!(worst <= 1e-3, "worst {worst:e}");
    assert!(by_active_set > 0);
}

/// The projection of `(2, 2, 2)` onto the unit ball cut by `x₂ ≤ 0.25`: `x₂ = 0.25` and
/// `(x₀, x₁)` on the circle of radius `√(1 − 1/16)` along `(1, 1)`, with ball multiplier
/// `λ = 2/x₀ − 1` (from `x − c + λx + µe₂ = 0`).
fn projection_on_ball_and_bound() -> (QcqpProblem, [f64; 3]) {
    let mut pr = QcqpProblem::new(3);
    let eye = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    pr.p = eye.to_vec();
    pr.q = vec![-2.0, -2.0, -2.0];
    pr.upper = vec![f64::INFINITY, f64::INFINITY, 0.25];
    pr.push_dense_quadratic("ball", &eye, vec![0.0; 3], -0.5)
        .unwrap();
    let r = (1.0f64 - 0.0625).sqrt() / 2f64.sqrt();
    (pr, [r, r, 0.25])
}

#[test]
fn active_ball_and_bound_are_found_by_the_active_set_method() {
    let (pr, exact) = projection_on_ball_and_bound();
    // From a cold start (x = 0, where the ball's gradient vanishes): the unconstrained point,
    // then the ball, then the bound join the working set.
    let settings = Settings::<f64>::default()
        .with_active_set(true)
        .with_polish(false);
    let on = pr.solve_hmpc::<f64>(&settings).unwrap();
    assert_eq!(on.status, Status::Solved);
    assert!(on.active_set);
    assert_eq!(on.iterations, 0);
    assert!(x_error(&on, &exact) <= 1e-10, "{:?}", on.x);
    let lambda = 2.0 / exact[0] - 1.0;
    assert!((on.quad_multipliers[0] - lambda).abs() <= 1e-10);
    let on32 = pr
        .solve_hmpc::<f32>(&Settings::default().with_active_set(true))
        .unwrap();
    assert!(on32.active_set && on32.status == Status::Solved);
    assert!(x_error(&on32, &exact) <= 1e-6);
}

#[test]
fn a_working_set_that_does_not_settle_goes_to_the_interior_point() {
    // ½‖x − c‖² over the box [−1, 1]¹²: every bound is active at the clamp of c. The method
    // adds one violated constraint per Newton step, and twelve, with the step that confirms
    // them, do not fit in its twelve steps.
    let n = 12;
    let mut pr = QcqpProblem::new(n);
    for i in 0..n {
        pr.p[i * n + i] = 1.0;
        pr.q[i] = if i % 2 == 0 { -3.0 } else { 2.0 + i as f64 };
    }
    pr.lower = vec![-1.0; n];
    pr.upper = vec![1.0; n];
    let settings = Settings::<f64>::default()
        .with_active_set(true)
        .with_polish(false);
    let r = pr.solve_hmpc::<f64>(&settings).unwrap();
    assert_eq!(r.status, Status::Solved);
    assert!(!r.active_set && r.iterations > 0);
    for (i, x) in r.x.iter().enumerate() {
        let clamp = (-pr.q[i]).clamp(-1.0, 1.0);
        assert!((x - clamp).abs() <= 1e-7, "x[{i}] = {x}");
    }
    // With only a few bounds active it stays with the active set, from a warm start too.
    pr.lower = vec![-100.0; n];
    pr.lower[0] = 0.0;
    pr.upper = vec![100.0; n];
    pr.upper[1] = -4.0;
    let warm = vec![0.5; n];
    let r = pr
        .solve_hmpc_from::<f64>(&settings, Start::WarmPrimal, Some(&warm), None)
        .unwrap();
    assert!(r.active_set && r.status == Status::Solved);
    assert!((r.x[1] + 4.0).abs() <= 1e-10 && (r.x[0] - 3.0).abs() <= 1e-10);
}

/// The projection of `(2, 0)` onto the unit disc, `(1, 0)`: with the disc in the working set
/// Newton converges quadratically from `(2, 0)` (1.25, 1.025, 1.0003, …).
fn projection_on_disc() -> QcqpProblem {
    let mut pr = QcqpProblem::new(2);
    let eye = [1.0, 0.0, 0.0, 1.0];
    pr.p = eye.to_vec();
    pr.q = vec![-2.0, 0.0];
    pr.push_dense_quadratic("disc", &eye, vec![0.0; 2], -0.5)
        .unwrap();
    pr
}

#[test]
fn the_active_set_method_stops_at_the_first_point_within_the_tolerances() {
    // It returns as soon as its candidate meets the tolerances it is judged by, instead of
    // stepping on until Newton's step is at rounding (which takes 7 steps here at any
    // tolerance): looser tolerances take fewer steps, and each point is as close as its
    // tolerance asks. Measured: 4, 5 and 6 steps, x errors 3e-4, 5e-8 and 1e-12.
    let pr = projection_on_disc();
    let mut last_steps = 0;
    for tol in [1e-2, 1e-3, 1e-10] {
        let settings = Settings::<f64>::default()
            .with_tolerance(tol)
            .with_active_set(true)
            .with_polish(false);
        let r = pr.solve_hmpc::<f64>(&settings).unwrap();
        assert!(r.active_set && r.status == Status::Solved, "{r:?}");
        let error = x_error(&r, &[1.0, 0.0]);
        println!(
            "tolerance {tol:e}: {} Newton steps, x error {error:.1e}",
            r.newton_steps
        );
        assert!(error <= tol, "tolerance {tol:e}: x error {error:e}");
        assert!(r.newton_steps > last_steps, "tolerance {tol:e}: {r:?}");
        last_steps = r.newton_steps;
    }
    // The unconstrained step, the disc added, Newton onto the circle, and no step after the
    // first point within 1e-10.
    assert_eq!(last_steps, 6);
}

#[test]
fn a_candidate_outside_the_tolerances_goes_to_the_interior_point() {
    // In f32 the Newton steps onto the circle stall at rounding (~1e-7), far above a 1e-12
    // tolerance: the active set's candidate is finite but not good enough, and must not be
    // returned as its solution.
    let settings = Settings::<f32>::default()
        .with_tolerance(1e-12)
        .with_active_set(true)
        .with_polish(false);
    let r = projection_on_disc().solve_hmpc::<f32>(&settings).unwrap();
    assert!(!r.active_set, "{r:?}");
    assert_eq!(r.newton_steps, 0);
}

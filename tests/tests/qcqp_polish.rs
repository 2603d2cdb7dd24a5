//! The active-set polish (`Settings::polish`): what it buys in f32 on the MPC shape, that it
//! never costs f64 accuracy, and hand-solved active constraints to f32 rounding.

use hmpc::clarabel_ref::{reference_settings, solve_clarabel};
use hmpc::qcqp::random::{feasible, Rng, Shape};
use hmpc::qcqp::QcqpProblem;
use hmpc_core::qcqp::{Settings, Status};

use crate::common;
use common::{x_error, SHAPES};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn polish_brings_f32_within_1e3_of_clarabel_on_the_mpc_shape() {
    let (mut with, mut without) = (vec![], vec![]);
    let mut polished = 0;
    for seed in 0..60u64 {
        let problem = feasible(Shape::MPC, &mut Rng::new(seed * 7919 + 13));
        let reference = solve_clarabel(&problem, reference_settings(1e-12)).unwrap();
        // Clarabel mostly ends `AlmostSolved` here at 1e-12; its x is then still 1e-5-close.
        assert!(reference.status.has_solution(), "seed {seed}");
        let settings = Settings::<f32>::default().with_tolerance(1e-6);
        let on = problem.solve_hmpc::<f32>(&settings).unwrap();
        let off = problem
            .solve_hmpc::<f32>(&settings.with_polish(false))
            .unwrap();
        assert!(
            on.status.has_solution() && off.status.has_solution(),
            "seed {seed}"
        );
        polished += usize::from(on.polished);
        with.push(x_error(&on, &reference.x));
        without.push(x_error(&off, &reference.x));
    }
    let worst = |v: &[f64]| v.iter().cloned().fold(0.0, f64::max);
    println!(
        "f32, MPC shape, {} cases: x error median {:.1e} worst {:.1e} with the polish \
         ({polished} of {} kept), median {:.1e} worst {:.1e} without",
        with.len(),
        median(with.clone()),
        worst(&with),
        with.len(),
        median(without.clone()),
        worst(&without)
    );
    assert!(worst(&with) <= 1e-3, "worst {:e}", worst(&with));
    // The interior point alone stops 1e-4-close; the polish gets to f32 rounding.
    assert!(
        polished * 10 >= with.len() * 9,
        "polish kept in {polished} of {}",
        with.len()
    );
    assert!(median(with) * 100.0 <= median(without));
}

#[test]
fn polish_never_costs_f64_accuracy() {
    // The shapes with inequalities of every kind, and the MPC's.
    let shapes = [SHAPES[1], SHAPES[3], SHAPES[4]];

    for shape in shapes {
        for seed in 0..20u64 {
            let problem = feasible(shape, &mut Rng::new(seed));
            let settings = Settings::<f64>::default().with_tolerance(1e-10);
            let on = problem.solve_hmpc::<f64>(&settings).unwrap();
            let off = problem
                .solve_hmpc::<f64>(&settings.with_polish(false))
                .unwrap();
            assert!(on.status.has_solution() && off.status.has_solution());
            // No worse in objective, and feasible.
            let slack = 1e-9 * off.objective.abs().max(1.0);
            assert!(on.objective <= off.objective + slack, "seed {seed}");
            // Where Clarabel is exact, no further from it.
            let reference = solve_clarabel(&problem, reference_settings(1e-12)).unwrap();
            if reference.status == Status::Solved {
                let (e_on, e_off) = (x_error(&on, &reference.x), x_error(&off, &reference.x));
                assert!(e_on <= e_off.max(1e-9), "seed {seed}: {e_on:e} > {e_off:e}");
            }
            assert!(problem.max_violation(&on.x) <= 1e-9);
        }
    }
}

#[test]
fn active_ball_and_bound_are_hit_to_f32_rounding() {
    // min −x₀ − x₁ − x₂ on the unit ball with x₂ ≤ 0.25: x₂ = 0.25 and (x₀, x₁) on the circle
    // of radius √(1 − 1/16), along (1, 1).
    let mut pr = QcqpProblem::new(3);
    pr.q = vec![-1.0, -1.0, -1.0];
    pr.upper = vec![f64::INFINITY, f64::INFINITY, 0.25];
    let eye = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    pr.push_dense_quadratic("ball", &eye, vec![0.0; 3], -0.5)
        .unwrap();
    let r = (1.0f64 - 0.0625).sqrt() / 2f64.sqrt();
    let exact = [r, r, 0.25];
    let on = pr.solve_hmpc::<f32>(&Settings::default()).unwrap();
    let off = pr
        .solve_hmpc::<f32>(&Settings::default().with_polish(false))
        .unwrap();
    assert_eq!(on.status, Status::Solved);
    assert!(on.polished);
    let err = x_error(&on, &exact);
    assert!(err <= 1e-6, "polished error {err:e}");
    assert!(err <= x_error(&off, &exact));
}

#[test]
fn polish_finishes_a_solve_cut_short_by_max_iter() {
    // Five iterations are not enough for the MPC shape (it needs about 12 in f64), but they
    // find the active set: the polish then lands on the solution.
    let problem = feasible(Shape::MPC, &mut Rng::new(3));
    let reference = solve_clarabel(&problem, reference_settings(1e-12)).unwrap();
    assert!(reference.status.has_solution());
    let settings = Settings::<f64>::default().with_max_iter(5);
    let off = problem
        .solve_hmpc::<f64>(&settings.with_polish(false))
        .unwrap();
    assert_eq!(off.status, Status::MaxIterations);
    let on = problem.solve_hmpc::<f64>(&settings).unwrap();
    assert!(on.polished);
    assert_eq!(on.status, Status::Solved);
    let err = x_error(&on, &reference.x);
    assert!(err <= 1e-5, "x error {err:e}");
    assert!(problem.max_violation(&on.x) <= 1e-8);
}

/// `‖b_c‖∞` of the conic form (`b`, `h`, the finite bounds, `1 ∓ r` of each quadratic
/// constraint's cone), the scale of the primal tolerance's relative part.
fn conic_rhs_norm(problem: &QcqpProblem) -> f64 {
    let bounds = problem
        .upper
        .iter()
        .chain(&problem.lower)
        .filter(|v| v.is_finite());
    let cones = problem
        .quadratic
        .iter()
        .flat_map(|c| [1.0 - c.r, 1.0 + c.r]);
    problem
        .b
        .iter()
        .chain(&problem.h)
        .chain(bounds)
        .copied()
        .chain(cones)
        .fold(0.0, |m, v| m.max(v.abs()))
}

/// After a polish the status says which tolerances the polished point meets, by its reported
/// residuals and gap: `Solved` the full ones, `AlmostSolved` only the reduced ones; where it
/// meets neither, the interior point's own status stays (`MaxIterations`, `NumericalError`).
/// In f32 with full tolerances of 1e-9, out of its reach, and iteration budgets from 1 to 50,
/// so that the polish ends on each side of the reduced tolerance (1e-3). The dual objective
/// of a polished point is `objective − gap`, never above the objective.
#[test]
fn the_status_after_a_polish_follows_the_tolerances_its_point_meets() {
    let reduced = 1e-3;
    let (mut meets, mut fails) = (0, 0);
    for shape in SHAPES.iter().chain([Shape::MPC].iter()) {
        for seed in 0..20u64 {
            let problem = feasible(*shape, &mut Rng::new(seed * 7919 + 13));
            let (bc, q) = (
                conic_rhs_norm(&problem),
                problem.q.iter().fold(0.0f64, |m, v| m.max(v.abs())),
            );
            for budget in [1, 2, 3, 5, 8, 50] {
                let settings = Settings::<f32>::default()
                    .with_max_iter(budget)
                    .with_tolerance(1e-9);
                let r = problem.solve_hmpc::<f32>(&settings).unwrap();
                if !r.polished {
                    continue;
                }
                let case = format!("{shape:?} seed {seed} budget {budget}: {r:?}");
                assert!(r.dual_objective <= r.objective, "{case}");
                let scale = 1.0 + r.objective.abs();
                assert!(
                    ((r.objective - r.dual_objective) - r.gap).abs() <= 1e-6 * scale,
                    "{case}"
                );
                // `meets_tolerances` with the reduced tolerance, a factor 2 clear of its
                // threshold either way (the solver compares in f32).
                let within = |f: f64| {
                    r.primal_residual <= f * reduced * (1.0 + bc)
                        && r.dual_residual <= f * reduced * (1.0 + q)
                        && r.gap <= f * reduced * r.objective.abs().max(1.0)
                };
                if within(0.5) {
                    meets += 1;
                    assert!(
                        matches!(r.status, Status::Solved | Status::AlmostSolved),
                        "{case}"
                    );
                } else if !within(2.0) {
                    fails += 1;
                    let interior_point = problem
                        .solve_hmpc::<f32>(&settings.with_polish(false))
                        .unwrap();
                    assert_eq!(r.status, interior_point.status, "{case}");
                }
            }
        }
    }
    println!("polished points within the reduced tolerance: {meets}, outside it: {fails}");
    assert!(meets > 100 && fails > 5, "{meets} within, {fails} outside");
}

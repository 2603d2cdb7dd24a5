//! hmpc's QCQP solver against Clarabel on random feasible, strictly convex QCQPs of several
//! shapes, including the MPC's (80 variables, 40 equalities, 160 bound rows, 10 rank-2
//! quadratic constraints), in f64 and f32.

use hmpc::clarabel_ref::{reference_settings, solve_clarabel};
use hmpc::qcqp::random::{feasible, Rng, Shape};
use hmpc::qcqp::{QcqpProblem, QcqpResult};
use hmpc_core::qcqp::{Settings, Status};
use proptest::prelude::*;

use crate::common;
use common::{x_error, SHAPES};

fn reference(problem: &QcqpProblem) -> QcqpResult {
    let r =
        solve_clarabel(problem, reference_settings(1e-12)).expect("clarabel accepts the problem");
    assert!(r.status.has_solution(), "clarabel: {:?}", r.status);
    r
}

/// `(objective relative difference, ‖x − x_ref‖∞ / (1 + ‖x_ref‖∞))`.
fn agreement(ours: &QcqpResult, theirs: &QcqpResult) -> (f64, f64) {
    let obj = (ours.objective - theirs.objective).abs() / theirs.objective.abs().max(1.0);
    (obj, x_error(ours, &theirs.x))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn f64_agrees_with_clarabel(seed in any::<u64>(), shape in 0usize..SHAPES.len()) {
        let problem = feasible(SHAPES[shape], &mut Rng::new(seed));
        let theirs = reference(&problem);
        let ours = problem.solve_hmpc::<f64>(&Settings::default().with_tolerance(1e-12)).unwrap();
        prop_assert!(ours.status.has_solution(), "{:?}", ours.status);
        prop_assert!(problem.max_violation(&ours.x) <= 1e-7);
        let (obj, dx) = agreement(&ours, &theirs);
        if theirs.status == Status::AlmostSolved {
            // Clarabel stopped short of 1e-12 (on shapes 2 and 3 its x is then off by up to a
            // few 1e-6, the same at 1e-14, while ours at 1e-12 and 1e-14 agree to 1e-7): then
            // ours must be at least as good (both feasible).
            let slack = 1e-7 * theirs.objective.abs().max(1.0);
            prop_assert!(ours.objective <= theirs.objective + slack, "worse than Clarabel's almost-solution");
        } else {
            prop_assert!(obj <= 1e-7, "objective rel diff {obj:e}");
            prop_assert!(dx <= 1e-6, "x diff {dx:e}");
        }
    }

    #[test]
    fn f32_agrees_with_clarabel(seed in any::<u64>(), shape in 0usize..SHAPES.len()) {
        let problem = feasible(SHAPES[shape], &mut Rng::new(seed));
        let theirs = reference(&problem);
        let ours = problem.solve_hmpc::<f32>(&Settings::default().with_tolerance(1e-6)).unwrap();
        prop_assert!(ours.status.has_solution(), "{:?}", ours.status);
        let (obj, dx) = agreement(&ours, &theirs);
        prop_assert!(obj <= 1e-3, "objective rel diff {obj:e}");
        // Without the active-set polish about 2% of cases (10% of the MPC shape) reached 1e-3
        // to 3e-3 (the iteration runs out of f32 digits near µ ≈ 1e-4, docs/paper-notes.md).
        prop_assert!(dx <= 1e-3, "x diff {dx:e}");
    }
}

/// The MPC shape alone, many cases, with the figures printed (`--nocapture`).
#[test]
fn mpc_shape_agreement_figures() {
    let (mut worst64, mut worst32) = ((0.0f64, 0.0f64), (0.0f64, 0.0f64));
    let mut iterations = (0, 0, 0);
    let cases = 40;
    for seed in 0..cases {
        let problem = feasible(Shape::MPC, &mut Rng::new(7_000 + seed));
        let theirs = reference(&problem);
        let ours = problem
            .solve_hmpc::<f64>(&Settings::default().with_tolerance(1e-12))
            .unwrap();
        let ours32 = problem
            .solve_hmpc::<f32>(&Settings::default().with_tolerance(1e-6))
            .unwrap();
        assert!(
            ours.status.has_solution() && ours32.status.has_solution(),
            "seed {seed}: f64 {:?} ({} it), f32 {:?} ({} it)",
            ours.status,
            ours.iterations,
            ours32.status,
            ours32.iterations
        );
        let a = agreement(&ours, &theirs);
        let b = agreement(&ours32, &theirs);
        worst64 = (worst64.0.max(a.0), worst64.1.max(a.1));
        worst32 = (worst32.0.max(b.0), worst32.1.max(b.1));
        iterations.0 += ours.iterations;
        iterations.1 += ours32.iterations;
        iterations.2 += theirs.iterations;
    }
    println!(
        "MPC shape, {cases} cases: f64 worst obj {:.1e} x {:.1e}; f32 worst obj {:.1e} x {:.1e}; \
         mean iterations f64 {:.1} f32 {:.1} clarabel {:.1}",
        worst64.0,
        worst64.1,
        worst32.0,
        worst32.1,
        iterations.0 as f64 / cases as f64,
        iterations.1 as f64 / cases as f64,
        iterations.2 as f64 / cases as f64
    );
    assert!(worst64.0 <= 1e-7 && worst64.1 <= 1e-6);
    assert!(worst32.0 <= 1e-3 && worst32.1 <= 1e-3);
    let _ = Status::Solved;
}

//! Hand-solved QCQPs, degenerate and hard cases, infeasible and unbounded families (status
//! agrees with Clarabel), warm starts, and the compile-time front against the run-time one.

use hmpc::clarabel_ref::{reference_settings, solve_clarabel};
use hmpc::qcqp::random::{feasible, Rng, Shape};
use hmpc::qcqp::{QcqpProblem, QuadConstraint};
use hmpc_core::qcqp::{Settings, Start, Status};

use crate::common;
use common::{x_error, SHAPES};

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
}

fn identity(n: usize, scale: f64) -> Vec<f64> {
    let mut p = vec![0.0; n * n];
    for i in 0..n {
        p[i * n + i] = scale;
    }
    p
}

fn solve64(p: &QcqpProblem) -> hmpc::qcqp::QcqpResult {
    p.solve_hmpc::<f64>(&Settings::default())
        .expect("valid problem")
}

#[test]
fn unconstrained_qp_is_minus_p_inverse_q() {
    let mut pr = QcqpProblem::new(2);
    pr.p = vec![4.0, 1.0, 1.0, 3.0];
    pr.q = vec![1.0, 2.0];
    // P⁻¹ = [3, −1; −1, 4] / 11.
    let x = [-(3.0 - 2.0) / 11.0, -(-1.0 + 8.0) / 11.0];
    for r in [
        solve64(&pr),
        pr.solve_hmpc::<f32>(&Settings::default()).unwrap(),
    ] {
        assert_eq!(r.status, Status::Solved);
        assert!(close(&r.x, &x, 1e-4), "{:?}", r.x);
    }
}

#[test]
fn least_norm_point_of_a_hyperplane() {
    let n = 5;
    let mut pr = QcqpProblem::new(n);
    pr.p = identity(n, 1.0);
    pr.a = vec![1.0; n];
    pr.b = vec![1.0];
    let r = solve64(&pr);
    assert_eq!(r.status, Status::Solved);
    assert!(close(&r.x, &[0.2; 5], 1e-8), "{:?}", r.x);
    assert!((r.objective - 0.5 * 0.2).abs() < 1e-8);
}

#[test]
fn linear_cost_on_the_unit_ball_is_minus_q_over_norm() {
    let mut pr = QcqpProblem::new(3);
    pr.q = vec![1.0, -2.0, 2.0];
    // ½‖x‖² − ½ ≤ 0, i.e. ‖x‖ ≤ 1, active: x = −q/‖q‖ = −q/3.
    pr.push_dense_quadratic("ball", &identity(3, 1.0), vec![0.0; 3], -0.5)
        .unwrap();
    let r = solve64(&pr);
    assert_eq!(r.status, Status::Solved);
    assert!(
        close(&r.x, &[-1.0 / 3.0, 2.0 / 3.0, -2.0 / 3.0], 1e-7),
        "{:?}",
        r.x
    );
    assert!((r.objective + 3.0).abs() < 1e-7);
    // The multiplier: q + λ x = 0 ⇒ λ = ‖q‖ = 3.
    assert!(
        (r.quad_multipliers[0] - 3.0).abs() < 1e-4,
        "{:?}",
        r.quad_multipliers
    );
}

#[test]
fn box_constrained_distance_is_clipping() {
    let c = [2.0, -3.0, 0.25];
    let mut pr = QcqpProblem::new(3);
    pr.p = identity(3, 1.0);
    pr.q = c.iter().map(|v| -v).collect();
    pr.lower = vec![-1.0; 3];
    pr.upper = vec![1.0, 1.0, f64::INFINITY];
    let r = solve64(&pr);
    assert_eq!(r.status, Status::Solved);
    assert!(close(&r.x, &[1.0, -1.0, 0.25], 1e-8), "{:?}", r.x);
}

fn small_lp() -> QcqpProblem {
    // max x + y s.t. x + 2y ≤ 4, 3x + y ≤ 6, x, y ≥ 0: vertex (1.6, 1.2), value 2.8.
    let mut pr = QcqpProblem::new(2);
    pr.q = vec![-1.0, -1.0];
    pr.g = vec![1.0, 2.0, 3.0, 1.0];
    pr.h = vec![4.0, 6.0];
    pr.lower = vec![0.0; 2];
    pr
}

#[test]
fn linear_program_vertex() {
    let r = solve64(&small_lp());
    assert_eq!(r.status, Status::Solved);
    assert!(close(&r.x, &[1.6, 1.2], 1e-7), "{:?}", r.x);
    assert!((r.objective + 2.8).abs() < 1e-7);
}

#[test]
fn redundant_equalities_and_scaling() {
    let base = feasible(
        Shape {
            n: 12,
            n_eq: 3,
            n_ineq: 4,
            bounds: true,
            n_quad: 2,
            rank: 2,
        },
        &mut Rng::new(5),
    );
    let reference = solve_clarabel(&base, reference_settings(1e-12)).unwrap();
    // Redundant: repeat the equality rows (one of them scaled).
    let mut redundant = base.clone();
    let n = base.n;
    redundant.a.extend_from_slice(&base.a[..n]);
    redundant.b.push(base.b[0]);
    redundant.a.extend(base.a[n..2 * n].iter().map(|v| 2.0 * v));
    redundant.b.push(2.0 * base.b[1]);
    let tight = Settings::default().with_tolerance(1e-11);
    let r = redundant.solve_hmpc::<f64>(&tight).unwrap();
    assert!(r.status.has_solution(), "{:?}", r.status);
    assert!(
        close(&r.x, &reference.x, 1e-5),
        "redundant equalities: {:?} {} it, diff {:e}",
        r.status,
        r.iterations,
        r.x.iter()
            .zip(&reference.x)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    );
    // Tiny and huge cost scales: same minimiser, objective scaled.
    for scale in [1e-4, 1e4] {
        let mut scaled = base.clone();
        scaled.p.iter_mut().for_each(|v| *v *= scale);
        scaled.q.iter_mut().for_each(|v| *v *= scale);
        let r = scaled
            .solve_hmpc::<f64>(&Settings::default().with_tolerance(1e-11 * scale.min(1.0)))
            .unwrap();
        assert!(r.status.has_solution(), "scale {scale}: {:?}", r.status);
        // At cost scale 1e4 against unit-scale constraints x agrees to ~2e-5 (no equilibration).
        assert!(
            close(&r.x, &reference.x, 1e-4),
            "scale {scale}: {:?} {:?}",
            r.status,
            r.x
        );
        assert!(
            (r.objective / scale - reference.objective).abs()
                <= 1e-6 * reference.objective.abs().max(1.0)
        );
    }
}

#[test]
fn no_inequalities_at_all() {
    let pr = feasible(
        Shape {
            n: 10,
            n_eq: 4,
            n_ineq: 0,
            bounds: false,
            n_quad: 0,
            rank: 0,
        },
        &mut Rng::new(3),
    );
    let r = solve64(&pr);
    let c = solve_clarabel(&pr, reference_settings(1e-10)).unwrap();
    assert_eq!(r.status, Status::Solved);
    assert!(close(&r.x, &c.x, 1e-7));
}

/// Infeasible and unbounded families: both solvers report the same status.
#[test]
fn infeasible_and_unbounded_statuses_agree_with_clarabel() {
    let mut cases: Vec<(&str, QcqpProblem, Status)> = Vec::new();
    // Equality out of reach of the box.
    let mut p = QcqpProblem::new(2);
    p.p = identity(2, 1.0);
    p.a = vec![1.0, 1.0];
    p.b = vec![3.0];
    p.lower = vec![0.0; 2];
    p.upper = vec![1.0; 2];
    cases.push(("equality vs box", p, Status::PrimalInfeasible));
    // Unit ball and a half-space that misses it.
    let mut p = QcqpProblem::new(2);
    p.q = vec![1.0, 0.0];
    p.push_dense_quadratic("ball", &identity(2, 1.0), vec![0.0; 2], -0.5)
        .unwrap();
    p.g = vec![-1.0, 0.0];
    p.h = vec![-2.0];
    cases.push(("ball vs half-space", p, Status::PrimalInfeasible));
    // Two disjoint balls.
    let mut p = QcqpProblem::new(2);
    p.p = identity(2, 1.0);
    p.push_dense_quadratic("ball 1", &identity(2, 1.0), vec![0.0; 2], -0.5)
        .unwrap();
    p.quadratic.push(QuadConstraint {
        l_cols: vec![vec![1.0, 0.0], vec![0.0, 1.0]],
        q: vec![-3.0, 0.0],
        r: 4.0,
    });
    cases.push(("disjoint balls", p, Status::PrimalInfeasible));
    // Unbounded LP ray.
    let mut p = QcqpProblem::new(2);
    p.q = vec![-1.0, 0.5];
    p.lower = vec![0.0; 2];
    cases.push(("LP ray", p, Status::DualInfeasible));
    // Singular P with a descent direction in its null space.
    let mut p = QcqpProblem::new(3);
    p.p = vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0];
    p.q = vec![0.0, 1.0, -1.0];
    p.a = vec![1.0, 1.0, 0.0];
    p.b = vec![1.0];
    cases.push(("flat direction", p, Status::DualInfeasible));
    // Random infeasible family: a random feasible problem plus a contradicting equality.
    for seed in 0..10 {
        let mut p = feasible(
            Shape {
                n: 8,
                n_eq: 1,
                n_ineq: 3,
                bounds: true,
                n_quad: 2,
                rank: 2,
            },
            &mut Rng::new(seed),
        );
        let n = p.n;
        let row = p.a[..n].to_vec();
        p.a.extend(row);
        p.b.push(p.b[0] + 1.0);
        cases.push(("contradicting equalities", p, Status::PrimalInfeasible));
    }
    for (name, p, expected) in cases {
        let ours = solve64(&p);
        let theirs = solve_clarabel(&p, reference_settings(1e-8)).unwrap();
        assert_eq!(theirs.status, expected, "{name}: clarabel");
        assert_eq!(
            ours.status, expected,
            "{name}: hmpc ({} it)",
            ours.iterations
        );
        let ours32 = p.solve_hmpc::<f32>(&Settings::default()).unwrap();
        assert_eq!(ours32.status, expected, "{name}: hmpc f32");
    }
}

#[test]
fn warm_start_from_the_solution_converges_to_it() {
    let pr = feasible(Shape::MPC, &mut Rng::new(11));
    let cold = solve64(&pr);
    assert_eq!(cold.status, Status::Solved);
    // Shift-like perturbation of the previous solution, as an MPC step would give.
    let start: Vec<f64> = cold.x.iter().map(|v| v * 0.99).collect();
    let warm = pr
        .solve_hmpc_from::<f64>(&Settings::default(), Start::WarmPrimal, Some(&start), None)
        .unwrap();
    assert_eq!(warm.status, Status::Solved);
    assert!(close(&warm.x, &cold.x, 1e-6));
    println!(
        "MPC shape: cold {} iterations, warm (primal) {} iterations",
        cold.iterations, warm.iterations
    );
}

#[test]
fn const_generic_front_matches_the_run_time_front() {
    type Small = hmpc_core::qcqp_type!(f64; 6, 1, 2, 1, 2);
    type Small32 = hmpc_core::qcqp_type!(f32; 6, 1, 2, 1, 2);
    let pr = feasible(SHAPES[1], &mut Rng::new(9));
    let reference = solve64(&pr);
    let mut s = Box::new(Small::new());
    let mut s32 = Box::new(Small32::new());
    for i in 0..6 {
        for j in 0..6 {
            s.p[i][j] = pr.p[i * 6 + j];
            s32.p[i][j] = pr.p[i * 6 + j] as f32;
        }
        s.q[i] = pr.q[i];
        s.a[0][i] = pr.a[i];
        s.lower[i] = pr.lower[i];
        s.upper[i] = pr.upper[i];
        s32.q[i] = pr.q[i] as f32;
        s32.a[0][i] = pr.a[i] as f32;
        s32.lower[i] = pr.lower[i] as f32;
        s32.upper[i] = pr.upper[i] as f32;
        for k in 0..2 {
            s.g[k][i] = pr.g[k * 6 + i];
            s32.g[k][i] = pr.g[k * 6 + i] as f32;
            s.quad_l[0][k][i] = pr.quadratic[0].l_cols[k][i];
            s32.quad_l[0][k][i] = pr.quadratic[0].l_cols[k][i] as f32;
        }
        s.quad_q[0][i] = pr.quadratic[0].q[i];
        s32.quad_q[0][i] = pr.quadratic[0].q[i] as f32;
    }
    s.b[0] = pr.b[0];
    s32.b[0] = pr.b[0] as f32;
    s.h = [pr.h[0], pr.h[1]];
    s32.h = [pr.h[0] as f32, pr.h[1] as f32];
    s.quad_r[0] = pr.quadratic[0].r;
    s32.quad_r[0] = pr.quadratic[0].r as f32;
    let info = s.solve(&Settings::default(), Start::Cold).unwrap();
    assert_eq!(info.status, Status::Solved);
    assert!(close(s.x(), &reference.x, 1e-12), "the same algorithm code");
    let info32 = s32.solve(&Settings::default(), Start::Cold).unwrap();
    assert!(info32.status.has_solution());
    let x32: Vec<f64> = s32.x().iter().map(|v| *v as f64).collect();
    assert!(close(&x32, &reference.x, 1e-3));
    // P comes back whole.
    assert_eq!(s.p[3][1], pr.p[3 * 6 + 1]);
    // Bad data names the field.
    s.q[2] = f64::NAN;
    let err = s.solve(&Settings::default(), Start::Cold).unwrap_err();
    assert!(err.to_string().contains("`q`"), "{err}");
}

#[test]
fn zero_variables_return_without_panicking() {
    use hmpc_core::qcqp::{solve, Dims, ProblemRef, Workspace};
    let dims = Dims {
        n: 0,
        n_eq: 0,
        n_ineq: 0,
        n_quad: 0,
        rank: 0,
    };
    let mut buffer = vec![0.0f64; dims.workspace_len()];
    let mut ws = Workspace::from_buffer(dims, &mut buffer).unwrap();
    let mut p: [f64; 0] = [];
    let mut problem = ProblemRef {
        dims,
        p: &mut p,
        q: &[],
        a: &[],
        b: &[],
        g: &[],
        h: &[],
        lower: &[],
        upper: &[],
        quad_l: &[],
        quad_q: &[],
        quad_r: &[],
    };
    for polish in [false, true] {
        let settings = Settings::default().with_polish(polish);
        let info = solve(&mut problem, &mut ws, &settings, Start::Cold).unwrap();
        // The empty problem is solved at objective 0 (the polish, which works on chunks of
        // n, must step aside rather than panic).
        assert_eq!(info.status, Status::Solved, "polish {polish}");
        assert_eq!(info.objective, 0.0);
    }
}

#[test]
fn a_non_finite_entry_is_named_by_field_and_index() {
    use hmpc_core::qcqp::{DataError, Dims, ProblemRef};
    let dims = Dims {
        n: 5,
        n_eq: 0,
        n_ineq: 0,
        n_quad: 1,
        rank: 2,
    };
    let check = |p: &mut [f64], quad_l: &[f64]| {
        let (q, lower, upper) = ([0.0; 5], [f64::NEG_INFINITY; 5], [f64::INFINITY; 5]);
        ProblemRef {
            dims,
            p,
            q: &q,
            a: &[],
            b: &[],
            g: &[],
            h: &[],
            lower: &lower,
            upper: &upper,
            quad_l,
            quad_q: &[0.0; 5],
            quad_r: &[-1.0],
        }
        .validate()
    };
    let quad_l = [0.5; 10];
    let mut p = [0.0; 25];
    assert_eq!(check(&mut p, &quad_l), Ok(()));
    // An entry of the upper triangle (row 3, column 4 is flat index 19) and one of quad_l,
    // with each kind of non-finite value.
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        p[19] = bad;
        let err = check(&mut p, &quad_l);
        assert_eq!(
            err,
            Err(DataError::NonFinite {
                field: "P",
                index: 19
            })
        );
        p[19] = 0.0;
        let mut l = quad_l;
        l[9] = bad;
        let err = check(&mut p, &l);
        assert_eq!(
            err,
            Err(DataError::NonFinite {
                field: "quad_l",
                index: 9
            })
        );
    }
    // Only the upper triangle is read: a NaN below the diagonal is not an error.
    p[4 * 5 + 3] = f64::NAN;
    assert_eq!(check(&mut p, &quad_l), Ok(()));
}

#[test]
fn a_variable_fixed_by_equal_bounds_is_accepted_and_held() {
    // min ½‖x‖² − x₀ − x₁ with x₁ fixed at 0.25 by lower = upper: x = (1, 0.25), in f64 and
    // f32, against Clarabel.
    let mut pr = QcqpProblem::new(2);
    pr.p = identity(2, 1.0);
    pr.q = vec![-1.0, -1.0];
    pr.lower = vec![f64::NEG_INFINITY, 0.25];
    pr.upper = vec![f64::INFINITY, 0.25];
    let reference = solve_clarabel(&pr, reference_settings(1e-9)).unwrap();
    for r in [
        solve64(&pr),
        pr.solve_hmpc::<f32>(&Settings::default()).unwrap(),
    ] {
        assert_eq!(r.status, Status::Solved);
        assert!(close(&r.x, &[1.0, 0.25], 1e-4), "{:?}", r.x);
        assert!(
            close(&r.x, &reference.x, 1e-4),
            "{:?} vs {:?}",
            r.x,
            reference.x
        );
    }
}

/// The README's example is ill-conditioned: the equality `x₀ + x₁ = 1` is tangent to the ball
/// `‖x‖² ≤ 0.5`, so the feasible set is the single point (0.5, 0.5) and the optimum is −3. With
/// the polish off, the interior point alone gets there to the refined accuracy of its
/// corrector steps: measured objective error 2.65e-7 in 33 iterations (4.14e-7 in 34 without
/// the corrector's iterative refinement).
#[test]
fn ill_conditioned_tangent_problem_without_polish_in_f64() {
    let mut pr = QcqpProblem::new(2);
    pr.p = identity(2, 2.0);
    pr.q = vec![-2.0, -5.0];
    pr.a = vec![1.0, 1.0];
    pr.b = vec![1.0];
    pr.g = vec![1.0, -1.0];
    pr.h = vec![0.5];
    pr.lower = vec![f64::NEG_INFINITY, -1.0];
    pr.upper = vec![2.0, f64::INFINITY];
    let root_two = 2f64.sqrt();
    pr.quadratic.push(QuadConstraint {
        l_cols: vec![vec![root_two, 0.0], vec![0.0, root_two]],
        q: vec![0.0, 0.0],
        r: -0.5,
    });
    let r = pr
        .solve_hmpc::<f64>(&Settings::default().with_polish(false))
        .unwrap();
    assert_eq!(r.status, Status::Solved);
    let error = (r.objective + 3.0).abs();
    assert!(error < 3.3e-7, "objective error {error:e}");
    assert!(r.iterations <= 33, "{} iterations", r.iterations);
    assert!(close(&r.x, &[0.5, 0.5], 1.1e-7), "{:?}", r.x);
}

/// Stopping on a badly scaled problem: with the objective's gradient 1e3 times the constraint
/// data, the dual residual is measured against the dual scale (‖q‖, ‖Px‖, ‖Aᵀz‖), not the
/// primal one. Measured in f32 on the two smallest random shapes: every solve ends solved (one
/// `almost_solved`) within 12 iterations at Clarabel's optimum; scaled by the primal scale
/// instead, four end `numerical_error`, two `dual_infeasible` and three run to 50 iterations.
#[test]
fn badly_scaled_gradients_stop_by_the_dual_scale_in_f32() {
    for (si, shape) in SHAPES.iter().enumerate().take(2) {
        for seed in 0..6u64 {
            let mut rng = Rng::new(seed * 31 + si as u64);
            let mut pr = feasible(*shape, &mut rng);
            for v in pr.q.iter_mut() {
                *v *= 1e3;
            }
            let r32 = pr
                .solve_hmpc::<f32>(&Settings::default().with_polish(false))
                .unwrap();
            let r64 = pr
                .solve_hmpc::<f64>(&Settings::default().with_polish(false))
                .unwrap();
            let case = format!("shape {si} seed {seed}");
            assert_eq!(r64.status, Status::Solved, "{case}");
            assert!(
                matches!(r32.status, Status::Solved | Status::AlmostSolved),
                "{case}: {:?}",
                r32.status
            );
            assert!(
                r32.iterations <= 12,
                "{case}: {} iterations",
                r32.iterations
            );
            // Both at Clarabel's optimum: the relative agreement measure of the solver tests,
            // to f64's and f32's accuracy on a problem of this scale.
            let reference = solve_clarabel(&pr, reference_settings(1e-10)).unwrap();
            assert_eq!(reference.status, Status::Solved, "{case}");
            let (e64, e32) = (x_error(&r64, &reference.x), x_error(&r32, &reference.x));
            assert!(e64 < 1e-6, "{case}: f64 error {e64:e}");
            assert!(e32 < 1e-2, "{case}: f32 error {e32:e}");
        }
    }
}

/// Stopping on badly scaled constraints: every constraint row (equalities, inequalities, the
/// quadratic constraints; not the bounds) multiplied by 1e3 is the same problem with a primal
/// scale 1e3 times larger, and the primal residual is judged relative to it. Measured in f32
/// on the random shape with every kind of row: each solve ends solved in 13–19 iterations at
/// Clarabel's optimum; with the relative tolerance divided by the primal scale instead, none
/// does (five `almost_solved`, one `numerical_error`). (The larger shapes scaled so end
/// `numerical_error` in f32 now and then either way: the solver does not equilibrate.)
#[test]
fn badly_scaled_constraints_stop_by_the_primal_scale_in_f32() {
    let k = 1e3;
    for seed in 0..6u64 {
        let mut pr = feasible(SHAPES[1], &mut Rng::new(seed * 37 + 1));
        for v in pr.a.iter_mut().chain(pr.b.iter_mut()) {
            *v *= k;
        }
        for v in pr.g.iter_mut().chain(pr.h.iter_mut()) {
            *v *= k;
        }
        for c in pr.quadratic.iter_mut() {
            for v in c.l_cols.iter_mut().flatten() {
                *v *= k.sqrt();
            }
            for v in c.q.iter_mut() {
                *v *= k;
            }
            c.r *= k;
        }
        let r32 = pr
            .solve_hmpc::<f32>(&Settings::default().with_polish(false))
            .unwrap();
        let case = format!("seed {seed}");
        assert_eq!(r32.status, Status::Solved, "{case}");
        assert!(
            r32.iterations <= 20,
            "{case}: {} iterations",
            r32.iterations
        );
        let reference = solve_clarabel(&pr, reference_settings(1e-10)).unwrap();
        assert_eq!(reference.status, Status::Solved, "{case}");
        let e32 = x_error(&r32, &reference.x);
        assert!(e32 < 1e-2, "{case}: f32 error {e32:e}");
    }
}

/// A strictly convex problem is never unbounded: with the gradient 1e3 times the rest of the
/// data, f32 iterates near `x = −P⁻¹q` have `‖Px‖ ≪ |qᵀx|`, which alone passed for a
/// certificate of unboundedness (13 of these 18 random problems ended `dual_infeasible`,
/// 11 at iteration 0). `Px = 0` is now judged against `‖P‖ ‖x‖`.
#[test]
fn strictly_convex_problems_with_large_gradients_are_not_unbounded_in_f32() {
    for (si, shape) in SHAPES.iter().enumerate().skip(2) {
        for seed in 0..6u64 {
            let mut rng = Rng::new(seed * 31 + si as u64);
            let mut pr = feasible(*shape, &mut rng);
            for v in pr.q.iter_mut() {
                *v *= 1e3;
            }
            let r = pr
                .solve_hmpc::<f32>(&Settings::default().with_polish(false))
                .unwrap();
            assert_ne!(r.status, Status::DualInfeasible, "shape {si} seed {seed}");
        }
    }
    // And a small one by hand: P = diag(1..6), q ~ −1e4, x_i ≤ 1e-2, Σx ≤ 1e-2.
    let n = 6;
    let mut pr = QcqpProblem::new(n);
    pr.p = (0..n * n)
        .map(|k| {
            if k % (n + 1) == 0 {
                1.0 + (k / (n + 1)) as f64
            } else {
                0.0
            }
        })
        .collect();
    pr.q = (0..n).map(|i| -1e4 * (1.0 + 0.3 * i as f64)).collect();
    pr.g = (0..(n + 1) * n)
        .map(|k| {
            if k / n == n || k / n == k % n {
                1.0
            } else {
                0.0
            }
        })
        .collect();
    pr.h = (0..=n).map(|i| 1e-2 * (1.0 + 0.1 * i as f64)).collect();
    let r32 = pr
        .solve_hmpc::<f32>(&Settings::default().with_polish(false))
        .unwrap();
    let r64 = solve64(&pr);
    assert_eq!(r64.status, Status::Solved);
    assert_eq!(r32.status, Status::Solved);
    assert!(close(&r32.x, &r64.x, 1e-4), "{:?} vs {:?}", r32.x, r64.x);
}

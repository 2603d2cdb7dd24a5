//! End-to-end: the MPC on the paper's scenario, closed loop with the nonlinear plant, against
//! the WBC on the same plant (issue 5's acceptance numbers), and determinism of the run.

use hmpc::cli::simulate_mpc::summary_json;
use hmpc::metrics::Metrics;
use hmpc::mpc_run::{Mode, MpcStats, PaperMpcController};
use hmpc::robots::{simulate_paper, Job};
use hmpc::run::{run, Run};
use hmpc::scenario::Scenario;
use hmpc::wbc_run::WbcController;

/// The MPC on the built-in paper scenario, as `hmpc paper` runs it.
fn simulate_mpc(mode: Mode, check: bool) -> (Run, MpcStats) {
    let job = Job::Mpc {
        mode,
        check,
        export: None,
    };
    let outcome = simulate_paper(&job, true).unwrap();
    (outcome.run, outcome.mpc.unwrap())
}

#[test]
fn mpc_beats_wbc_closed_loop_keeps_the_hierarchy_and_agrees_with_clarabel() {
    let scenario = Scenario::paper();
    let wbc = Metrics::of(&run(&scenario, &mut WbcController::new(), &mut |_, _| {}).unwrap());
    let (mpc_run, mpc) = simulate_mpc(Mode::ClosedLoop, true);
    let m = Metrics::of(&mpc_run);
    let ratio = m.accumulated_error_norm / wbc.accumulated_error_norm;
    println!(
        "{}\n{}\nratio {ratio}\n{}",
        wbc.summary(),
        m.summary(),
        mpc.to_json()
    );
    assert_eq!(mpc.fallback_steps, 0);
    assert_eq!(mpc.solver.status_counts.get("solved"), Some(&27));
    assert!(
        m.hierarchy_held_fraction >= 0.95,
        "{}",
        m.hierarchy_held_fraction
    );
    assert!(ratio <= 0.75, "ratio {ratio}");
    let a = &mpc.solver.agreement;
    assert!(a.problems >= 20, "{a:?}");
    assert!(a.max_objective_rel_diff <= 1e-6, "{a:?}");
}

#[test]
fn mpc_run_is_deterministic() {
    let strip = |mut v: serde_json::Value| {
        // Wall-clock timings differ between runs; everything else must not.
        if let Some(o) = v.as_object_mut() {
            o.remove("solve_time_us");
            o.remove("step_time_us");
        }
        v
    };
    let (r1, m1) = simulate_mpc(Mode::ClosedLoop, false);
    let (r2, m2) = simulate_mpc(Mode::ClosedLoop, false);
    assert_eq!(
        strip(summary_json(&r1, &m1, Mode::ClosedLoop)),
        strip(summary_json(&r2, &m2, Mode::ClosedLoop))
    );
    assert_eq!(r1.samples, r2.samples);
}

#[test]
fn paper_open_loop_mode_runs_on_the_prediction() {
    let scenario = Scenario::paper();
    let (r, m) = simulate_mpc(Mode::PaperOpenLoop, false);
    assert_eq!(r.samples.len(), scenario.steps + 1);
    // The linearised prediction drifts from the nominal without feedback; nearly all plans
    // must still solve (a failed one falls back to WBC for its window, counted).
    let solved = m.solver.status_counts.get("solved").copied().unwrap_or(0);
    assert!(solved >= 25, "{:?}", m.solver.status_counts);
    let metrics = Metrics::of(&r);
    assert!(metrics.accumulated_error_norm.is_finite());
}

#[test]
fn the_active_set_method_solves_every_plan_as_the_interior_point_would() {
    // At the solution of each plan of the paper run no hierarchy constraint is active, so the
    // active-set method tried first finishes every solve; the interior point alone (the
    // fallback) must give the same closed loop to its tolerance.
    let scenario = Scenario::paper();
    let settings = hmpc_core::mpc::scorpio::paper_settings();
    let mut with = PaperMpcController::paper(settings, false, None).unwrap();
    let first = run(&scenario, &mut with, &mut |_, _| {}).unwrap();
    assert_eq!(with.solver.stats.active_set_solves, 27);
    assert!(with.solver.stats.iterations.iter().all(|&i| i == 0));
    let mut without = PaperMpcController::paper(settings, false, None).unwrap();
    without.solver.inner.settings.active_set = false;
    let second = run(&scenario, &mut without, &mut |_, _| {}).unwrap();
    assert_eq!(without.solver.stats.active_set_solves, 0);
    assert!(without.solver.stats.iterations.iter().all(|&i| i > 0));
    assert_eq!(without.solver.stats.status_counts.get("solved"), Some(&27));
    let mut worst = 0.0f64;
    for (a, b) in first.samples.iter().zip(&second.samples) {
        for (x, y) in a.gamma.iter().zip(&b.gamma) {
            worst = worst.max((x - y).abs() / (1.0 + y.abs()));
        }
    }
    println!("largest torque difference, active set vs interior point: {worst:.1e}");
    assert!(worst <= 1e-5, "{worst:e}");
}

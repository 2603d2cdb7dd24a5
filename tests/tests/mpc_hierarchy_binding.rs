//! `plans_with_active_hierarchy`: a plan's hierarchy constraints bind when the same QCQP
//! without them costs less. None binds on the paper's run (the weights alone keep the wrist
//! ahead); a strong hierarchy (a margin) with the elbow weighted far above the wrist binds in
//! most plans.

use hmpc::robots::{simulate_file, Job};
use hmpc::scenario::set;

fn plans_with_active_hierarchy(overrides: &[&str]) -> (usize, usize) {
    let path = format!("{}/../scenarios/paper.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let file = set::load(&text, &path, &overrides).unwrap();
    let job = Job::closed_loop_mpc();
    let stats = simulate_file(&file, &job, true).unwrap().mpc.unwrap();
    (
        stats.solver.plans_with_active_hierarchy,
        stats.solver.times_us.len(),
    )
}

#[test]
fn the_paper_run_never_binds_and_a_strong_weighted_hierarchy_does() {
    assert_eq!(plans_with_active_hierarchy(&[]), (0, 27));
    let (binding, plans) =
        plans_with_active_hierarchy(&["tasks.1.weight=100", "mpc.hierarchy_margin=4e-4"]);
    assert!(binding * 2 > plans, "{binding} of {plans} plans");
    let (off, _) = plans_with_active_hierarchy(&[
        "tasks.1.weight=100",
        "mpc.hierarchy_margin=4e-4",
        "mpc.hierarchy=off",
    ]);
    assert_eq!(off, 0);
}

/// The MPC on `scenarios/<name>.toml` with its hierarchy constraints and without: they bind in
/// most plans, none binds without them, and the top task's accumulated error is lower with them.
fn the_hierarchy_keeps_the_top_task_ahead_in(name: &str) {
    let path = format!("{}/../scenarios/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    let job = Job::closed_loop_mpc();
    let run = |overrides: &[String]| {
        let file = set::load(&text, &path, overrides).unwrap();
        let out = simulate_file(&file, &job, true).unwrap();
        (hmpc::metrics::Metrics::of(&out.run), out.mpc.unwrap())
    };
    let (on, on_stats) = run(&[]);
    let (off, off_stats) = run(&["mpc.hierarchy=off".into()]);
    let plans = on_stats.solver.times_us.len();
    assert!(
        on_stats.solver.plans_with_active_hierarchy * 2 > plans,
        "{name}: {} of {plans} plans bind",
        on_stats.solver.plans_with_active_hierarchy
    );
    assert_eq!(off_stats.solver.plans_with_active_hierarchy, 0);
    assert_eq!((on_stats.fallback_steps, off_stats.fallback_steps), (0, 0));
    let (top_on, top_off) = (
        on.accumulated_error_norm_by_task[0],
        off.accumulated_error_norm_by_task[0],
    );
    assert!(
        top_on < top_off,
        "{name}: top task {top_on} with the hierarchy, {top_off} without"
    );
}

#[test]
fn in_the_binding_scenario_the_hierarchy_keeps_the_top_task_ahead() {
    the_hierarchy_keeps_the_top_task_ahead_in("paper-binding");
}

#[test]
fn in_the_panda_binding_scenario_the_hierarchy_keeps_the_top_task_ahead() {
    // 35 of 40 plans bind; the end effector 0.6597 against 0.6726 without the constraints.
    the_hierarchy_keeps_the_top_task_ahead_in("panda-binding");
}

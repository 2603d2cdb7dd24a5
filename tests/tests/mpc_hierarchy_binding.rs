//! `plans_with_active_hierarchy`: a plan's hierarchy constraints bind when the same QCQP
//! without them costs less. None binds on the paper's run (the weights alone keep the wrist
//! ahead); a strong hierarchy (a margin) with the elbow weighted far above the wrist binds in
//! most plans.

use hmpc::mpc_run::Mode;
use hmpc::robots::{simulate_file, Job};
use hmpc::scenario::set;

fn plans_with_active_hierarchy(overrides: &[&str]) -> (usize, usize) {
    let path = format!("{}/../scenarios/paper.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let file = set::load(&text, &path, &overrides).unwrap();
    let job = Job::Mpc {
        mode: Mode::ClosedLoop,
        check: false,
        export: None,
    };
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

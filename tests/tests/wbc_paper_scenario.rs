//! The WBC on the paper's §IV scenario, closed loop with the nonlinear plant: deterministic,
//! and the wrist (higher priority) error below the elbow error at most samples.

use hmpc::metrics::Metrics;
use hmpc::run::run;
use hmpc::scenario::Scenario;
use hmpc::wbc_run::WbcController;

fn wbc_run() -> Metrics {
    let scenario = Scenario::paper();
    let mut wbc = WbcController::new();
    let result = run(&scenario, &mut wbc, &mut |_, _| {}).expect("WBC run");
    Metrics::of(&result)
}

#[test]
fn wbc_paper_run_is_deterministic_and_keeps_the_hierarchy() {
    let a = wbc_run();
    println!("{}", a.summary());
    let b = wbc_run();
    assert_eq!(a.to_json().to_string(), b.to_json().to_string());
    assert_eq!(a.steps, 80);
    assert!(
        a.hierarchy_held_fraction > 0.5,
        "{}",
        a.hierarchy_held_fraction
    );
}

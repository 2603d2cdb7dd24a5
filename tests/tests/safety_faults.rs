//! `scenarios/paper-faults.toml`: the paper's scenario with the URDF's torque limits and one
//! fault of each kind. Both controllers ride through: every fault is injected, every bad
//! sample rejected, every torque within its limit, and the accumulated error within a few
//! per cent of the same run without the faults.

use hmpc::metrics::Metrics;
use hmpc::robots::{simulate_file, Job};
use hmpc::scenario::set;

#[test]
fn the_fault_scenario_is_ridden_through_by_both_controllers() {
    let path = format!(
        "{}/../scenarios/paper-faults.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap();
    let faulty = set::load(&text, &path, &[]).unwrap();
    let mut clean = faulty.clone();
    clean.faults.clear();
    let mpc = Job::closed_loop_mpc();
    for job in [Job::Wbc, mpc] {
        let with = simulate_file(&faulty, &job, true).unwrap();
        let without = simulate_file(&clean, &job, true).unwrap();
        let (m, c) = (Metrics::of(&with.run), Metrics::of(&without.run));
        println!(
            "{job:?}: {} with faults, {} without",
            m.accumulated_error_norm, c.accumulated_error_norm
        );
        assert_eq!(m.faults_injected, 6, "{job:?}");
        // The spikes, the NaN, the 3 frozen samples and the dropped one; not the saturation.
        assert_eq!(m.rejected_samples, 7, "{job:?}");
        assert_eq!(c.rejected_samples, 0, "{job:?}");
        let limit = m.torque_limit.clone().unwrap();
        for (t, l) in m.max_abs_torque.iter().zip(&limit) {
            assert!(t <= l, "{job:?}: {t} > {l}");
        }
        let change =
            (m.accumulated_error_norm - c.accumulated_error_norm).abs() / c.accumulated_error_norm;
        assert!(
            change < 0.05,
            "{job:?}: accumulated error moved by {change}"
        );
        if let Some(stats) = with.mpc {
            assert_eq!(stats.fallback_steps, 0);
            let solves = stats.solver.times_us.len();
            assert_eq!(stats.solver.status_counts.get("solved"), Some(&solves));
        }
    }
}

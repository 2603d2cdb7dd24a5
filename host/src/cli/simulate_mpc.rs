//! The MPC's report in `hmpc simulate --controller mpc` and `hmpc paper`: [`summary_json`] gives
//! the WBC run's keys plus `mode`, `solve_status_counts`, `fallback_steps`, `solve_time_us`
//! (median, max), `solver_iterations` (median, max), `active_set_solves` (re-plans the active-set
//! method solved without interior-point iterations), `step_time_us` (linearise + condense + solve
//! of a re-planning step), `max_hierarchy_slack` and `plans_with_active_hierarchy`.

use crate::metrics::Metrics;
use crate::mpc_run::{Mode, MpcStats};
use crate::run::Run;
use serde_json::Value;

/// The summary JSON of an MPC run: the shared metrics plus the MPC keys.
pub fn summary_json(run: &Run, stats: &MpcStats, mode: Mode) -> Value {
    let mut v = Metrics::of(run).to_json();
    if let (Value::Object(map), Value::Object(extra)) = (&mut v, stats.to_json()) {
        map.insert("mode".into(), Value::from(mode.name()));
        for (k, x) in extra {
            map.insert(k, x);
        }
    }
    v
}

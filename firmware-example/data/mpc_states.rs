// No recording yet: the MPC workload runs on the nominal trajectory's states.
// `scripts/firmware-data.py` overwrites this file from the host's closed-loop MPC run.

/// Where the states come from.
pub const SOURCE: &str = "none";
/// Plant state `[q; q̇]` at each control step of the host run.
pub const STATES: [[f64; 16]; 0] = [];

//! The robustness study: both controllers over a grid of model–plant mismatch, measurement
//! noise and torque limits (`hmpc study robustness`).
//!
//! Every grid point is a variant of the scenario file (`[plant] payload`, `mass_scale`,
//! `noise_q`, `noise_qd`, `noise_seed` and `[limits] torque`), so any point can be rerun alone
//! with `hmpc simulate --set …`. Points run in parallel (rayon); each is independent and its
//! noise seed derives from the study's seed and the point's index, so the result does not depend
//! on the number of threads.

use crate::metrics::Metrics;
use crate::robots::{simulate_file, Job, SimulateError};
use crate::scenario::file::{LimitScale, ScenarioFile, TorqueLimit};
use rayon::prelude::*;
use serde_json::{json, Value};

/// One point of the grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// Index in the grid (row-major over payload, mass scale, noise, torque limit).
    pub index: usize,
    /// Payload at the first task's frame, kg.
    pub payload: f64,
    /// Factor on every link's mass and inertia.
    pub mass_scale: f64,
    /// `[σ_q, σ_q̇]`.
    pub noise: [f64; 2],
    /// Factor on the URDF's torque limits (`None`: no limit).
    pub torque_scale: Option<f64>,
}

/// What one controller did at one point.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// `"wbc"` or `"mpc"`.
    pub controller: &'static str,
    /// The run's metrics, or why it stopped.
    pub result: Result<Summary, String>,
}

/// The numbers of a finished run.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// Σ over samples and tasks of ‖e‖, m.
    pub accumulated_error_norm: f64,
    /// The same per task.
    pub accumulated_error_norm_by_task: Vec<f64>,
    /// Share of samples with the hierarchy held.
    pub hierarchy_held_fraction: f64,
    /// MPC steps that fell back to the WBC (0 for the WBC).
    pub fallback_steps: usize,
    /// Samples the safety layer rejected.
    pub rejected_samples: u32,
    /// Largest commanded |Γ_j| per joint.
    pub max_abs_torque: Vec<f64>,
}

/// The study: every point with both controllers' outcomes.
#[derive(Clone, Debug, PartialEq)]
pub struct Study {
    /// Scenario name.
    pub scenario: String,
    /// Task names.
    pub tasks: Vec<String>,
    /// Points and outcomes, by index.
    pub points: Vec<(Point, [Outcome; 2])>,
}

/// The grid of `file`'s `[study]` table.
pub fn grid(file: &ScenarioFile) -> Result<Vec<Point>, String> {
    let s = &file.study;
    let mut limits = Vec::new();
    for (i, l) in s.torque_limit.iter().enumerate() {
        limits.push(match l {
            LimitScale::Named(n) if n == "none" => None,
            LimitScale::Scale(v) if v.is_finite() && *v > 0.0 => Some(*v),
            other => {
                return Err(format!(
                    "study.torque_limit.{i} = {other:?}: \"none\" or a positive factor"
                ))
            }
        });
    }
    let mut points = Vec::new();
    for &payload in &s.payload {
        for &mass_scale in &s.mass_scale {
            for &noise in &s.noise {
                for &torque_scale in &limits {
                    points.push(Point {
                        index: points.len(),
                        payload,
                        mass_scale,
                        noise,
                        torque_scale,
                    });
                }
            }
        }
    }
    if points.is_empty() {
        return Err("study: the grid is empty (every axis needs at least one value)".into());
    }
    Ok(points)
}

/// `file` at `point` (the noise seed derived from `seed` and the point's index).
pub fn variant(file: &ScenarioFile, point: &Point, seed: u64) -> ScenarioFile {
    let mut f = file.clone();
    f.plant.payload = point.payload;
    f.plant.mass_scale = point.mass_scale;
    f.plant.noise_q = point.noise[0];
    f.plant.noise_qd = point.noise[1];
    f.plant.noise_seed = seed
        .wrapping_mul(1_000_003)
        .wrapping_add(point.index as u64);
    match point.torque_scale {
        None => f.limits.torque = None,
        Some(scale) => {
            f.limits.torque = Some(TorqueLimit::Named("model".into()));
            f.limits.torque_scale = scale;
        }
    }
    f
}

/// Runs the study of `file` with `threads` worker threads (0: one per core); `tick` is called
/// after each finished point.
pub fn run(
    file: &ScenarioFile,
    seed: u64,
    threads: usize,
    tick: &(dyn Fn() + Sync),
) -> Result<Study, SimulateError> {
    let points = grid(file).map_err(SimulateError::Scenario)?;
    // A bad scenario is reported once, before the grid (its first point's WBC run checks it).
    if let Err(SimulateError::Scenario(e)) =
        simulate_file(&variant(file, &points[0], seed), &Job::Wbc, true)
    {
        return Err(SimulateError::Scenario(e));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| SimulateError::Run(format!("threads: {e}")))?;
    let mpc = Job::closed_loop_mpc();
    let results: Vec<(Point, [Outcome; 2])> = pool.install(|| {
        points
            .par_iter()
            .map(|p| {
                let f = variant(file, p, seed);
                let one = |controller: &'static str, job: &Job| Outcome {
                    controller,
                    result: simulate_file(&f, job, true)
                        .map(|o| {
                            let m = Metrics::of(&o.run);
                            Summary {
                                accumulated_error_norm: m.accumulated_error_norm,
                                accumulated_error_norm_by_task: m.accumulated_error_norm_by_task,
                                hierarchy_held_fraction: m.hierarchy_held_fraction,
                                fallback_steps: o.mpc.map_or(0, |s| s.fallback_steps),
                                rejected_samples: m.rejected_samples,
                                max_abs_torque: m.max_abs_torque,
                            }
                        })
                        .map_err(|e| e.to_string()),
                };
                let out = [one("wbc", &Job::Wbc), one("mpc", &mpc)];
                tick();
                (p.clone(), out)
            })
            .collect()
    });
    Ok(Study {
        scenario: file.name.clone(),
        tasks: file.tasks.iter().map(|t| t.name.clone()).collect(),
        points: results,
    })
}

impl Study {
    /// The whole study as JSON: every point with both controllers.
    pub fn to_json(&self) -> Value {
        let points: Vec<Value> = self
            .points
            .iter()
            .map(|(p, outs)| {
                let mut v = json!({
                    "index": p.index,
                    "payload": p.payload,
                    "mass_scale": p.mass_scale,
                    "noise_q": p.noise[0],
                    "noise_qd": p.noise[1],
                    "torque_limit_scale": p.torque_scale,
                });
                for o in outs {
                    v[o.controller] = match &o.result {
                        Ok(s) => json!({
                            "accumulated_error_norm": s.accumulated_error_norm,
                            "accumulated_error_norm_by_task": s.accumulated_error_norm_by_task,
                            "hierarchy_held_fraction": s.hierarchy_held_fraction,
                            "fallback_steps": s.fallback_steps,
                            "rejected_samples": s.rejected_samples,
                            "max_abs_torque": s.max_abs_torque,
                        }),
                        Err(e) => json!({"error": e}),
                    };
                }
                v
            })
            .collect();
        json!({"scenario": self.scenario, "tasks": self.tasks, "points": points})
    }

    /// One CSV row per point and controller.
    pub fn to_csv(&self) -> String {
        let mut out = String::from(
            "index,payload,mass_scale,noise_q,noise_qd,torque_limit_scale,controller,\
             accumulated_error_norm,hierarchy_held_fraction,fallback_steps,rejected_samples,\
             max_abs_torque,error\n",
        );
        for (p, outs) in &self.points {
            for o in outs {
                let scale = p.torque_scale.map_or("none".into(), |s| s.to_string());
                let head = format!(
                    "{},{},{},{},{},{},{}",
                    p.index, p.payload, p.mass_scale, p.noise[0], p.noise[1], scale, o.controller
                );
                match &o.result {
                    Ok(s) => {
                        let peak = s.max_abs_torque.iter().fold(0.0f64, |m, v| m.max(*v));
                        out += &format!(
                            "{head},{:.6},{:.4},{},{},{:.3},\n",
                            s.accumulated_error_norm,
                            s.hierarchy_held_fraction,
                            s.fallback_steps,
                            s.rejected_samples,
                            peak
                        );
                    }
                    Err(e) => out += &format!("{head},,,,,,\"{}\"\n", e.replace('"', "'")),
                }
            }
        }
        out
    }

    /// The point with everything at its nominal value but `axis`, for each value of that axis:
    /// the one-factor sweeps of the tables and figures.
    pub fn sweep(&self, axis: Axis) -> Vec<&(Point, [Outcome; 2])> {
        let nominal = |p: &Point, skip: Axis| {
            (skip == Axis::Payload || p.payload == 0.0)
                && (skip == Axis::MassScale || p.mass_scale == 1.0)
                && (skip == Axis::Noise || p.noise == [0.0, 0.0])
                && (skip == Axis::TorqueLimit || p.torque_scale.is_none())
        };
        self.points
            .iter()
            .filter(|(p, _)| nominal(p, axis))
            .collect()
    }

    /// The one-factor tables as text.
    pub fn table(&self) -> String {
        let mut s = format!(
            "robustness of '{}': each axis swept with the others at nominal (payload 0, mass \
             scale 1, no noise, no torque limit)\n",
            self.scenario
        );
        s += &format!(
            "{:<26} {:>12} {:>12} {:>8} {:>9} {:>9} {:>10}\n",
            "point", "WBC acc.", "MPC acc.", "ratio", "WBC held", "MPC held", "MPC fallb."
        );
        for axis in Axis::ALL {
            for (p, outs) in self.sweep(axis) {
                let label = axis.label(p);
                let acc = |o: &Outcome| match &o.result {
                    Ok(r) => format!("{:.3}", r.accumulated_error_norm),
                    Err(_) => "failed".into(),
                };
                let held = |o: &Outcome| match &o.result {
                    Ok(r) => format!("{:.3}", r.hierarchy_held_fraction),
                    Err(_) => "—".into(),
                };
                let ratio = match (&outs[0].result, &outs[1].result) {
                    (Ok(w), Ok(m)) => {
                        format!("{:.2}", m.accumulated_error_norm / w.accumulated_error_norm)
                    }
                    _ => "—".into(),
                };
                let fallback = match &outs[1].result {
                    Ok(r) => r.fallback_steps.to_string(),
                    Err(_) => "—".into(),
                };
                s += &format!(
                    "{label:<26} {:>12} {:>12} {ratio:>8} {:>9} {:>9} {fallback:>10}\n",
                    acc(&outs[0]),
                    acc(&outs[1]),
                    held(&outs[0]),
                    held(&outs[1])
                );
            }
        }
        s
    }
}

/// An axis of the grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Axis {
    /// Payload at the top task's frame.
    Payload,
    /// Mass and inertia scale.
    MassScale,
    /// Measurement noise.
    Noise,
    /// Torque limit.
    TorqueLimit,
}

impl Axis {
    /// Every axis, in the tables' order.
    pub const ALL: [Axis; 4] = [
        Axis::Payload,
        Axis::MassScale,
        Axis::Noise,
        Axis::TorqueLimit,
    ];

    /// The point's value on this axis, as a table label.
    pub fn label(self, p: &Point) -> String {
        match self {
            Axis::Payload => format!("payload {} kg", p.payload),
            Axis::MassScale => format!("mass scale {}", p.mass_scale),
            Axis::Noise => format!("noise {:e} / {:e}", p.noise[0], p.noise[1]),
            Axis::TorqueLimit => match p.torque_scale {
                None => "torque limit none".into(),
                Some(s) => format!("torque limit {s} x URDF"),
            },
        }
    }
}

//! Summary numbers of a [`Run`], the same for every controller.
//!
//! * `max_abs_error[task][axis] = max_i |x^d − x|` over the control samples `i = 0..=N`;
//! * `accumulated_error_norm = Σ_i Σ_k ‖e_k,i‖` (the paper's wrist and elbow) over the same samples (metres
//!   summed over samples; the paper does not define its accumulation, see README);
//! * `accumulated_error_norm_by_task[task] = Σ_i ‖e_task,i‖`;
//! * `hierarchy_held_fraction`: share of samples with `‖e_1‖ ≤ ‖e_2‖ ≤ …` (no higher-priority
//!   error larger than the one below it);
//! * `max_loop_residual`: largest `‖f_c(q)‖` at any plant step;
//! * `max_abs_torque[j]`: largest commanded `|Γ_j|`; `torque_limit[j]` the scenario's (or `null`);
//! * `faults_injected`, `rejected_samples`: the scenario's faults and the samples the
//!   controller's safety layer rejected.

use crate::run::Run;
use serde_json::{json, Map, Value};

/// Summary of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct Metrics {
    /// Controller name.
    pub controller: String,
    /// Task names by priority.
    pub task_names: Vec<String>,
    /// Max |error| per task and axis, m.
    pub max_abs_error: Vec<Vec<f64>>,
    /// `Σ_i Σ_k ‖e_k,i‖`, m.
    pub accumulated_error_norm: f64,
    /// `Σ_i ‖e_k,i‖` per task, m.
    pub accumulated_error_norm_by_task: Vec<f64>,
    /// Share of samples with `‖e_1‖ ≤ ‖e_2‖`.
    pub hierarchy_held_fraction: f64,
    /// Largest loop residual at any plant step, m.
    pub max_loop_residual: f64,
    /// Control steps.
    pub steps: usize,
    /// Largest commanded `|Γ_j|` per actuated joint, N·m.
    pub max_abs_torque: Vec<f64>,
    /// The scenario's torque limit per actuated joint, if any.
    pub torque_limit: Option<Vec<f64>>,
    /// Faults injected.
    pub faults_injected: usize,
    /// Samples the safety layer rejected.
    pub rejected_samples: u32,
}

impl Metrics {
    /// Computes the metrics of `run`.
    pub fn of(run: &Run) -> Self {
        let mut max_abs: Vec<Vec<f64>> =
            run.axis_names.iter().map(|a| vec![0.0; a.len()]).collect();
        let mut by_task = vec![0.0f64; run.task_names.len()];
        let mut held = 0usize;
        for s in &run.samples {
            let e = s.error();
            let n = s.error_norm();
            for (k, (max_k, e_k)) in max_abs.iter_mut().zip(&e).enumerate() {
                for (m, v) in max_k.iter_mut().zip(e_k) {
                    *m = m.max(v.abs());
                }
                by_task[k] += n[k];
            }
            if n.windows(2).all(|w| w[0] <= w[1]) {
                held += 1;
            }
        }
        let count = run.samples.len().max(1) as f64;
        Self {
            controller: run.controller.clone(),
            task_names: run.task_names.clone(),
            max_abs_error: max_abs,
            accumulated_error_norm: by_task.iter().sum(),
            accumulated_error_norm_by_task: by_task,
            hierarchy_held_fraction: held as f64 / count,
            max_loop_residual: run.max_loop_residual,
            steps: run.steps,
            max_abs_torque: run.samples.iter().fold(Vec::new(), |mut m: Vec<f64>, s| {
                m.resize(s.gamma.len(), 0.0);
                for (a, g) in m.iter_mut().zip(&s.gamma) {
                    *a = a.max(g.abs());
                }
                m
            }),
            torque_limit: run.torque_limit.clone(),
            faults_injected: run.faults_injected,
            rejected_samples: run.rejected_samples,
        }
    }

    /// The JSON object of `hmpc simulate --json`.
    pub fn to_json(&self) -> Value {
        let mut max_abs = Map::new();
        let mut by_task = Map::new();
        for k in 0..self.task_names.len() {
            max_abs.insert(self.task_names[k].to_string(), json!(self.max_abs_error[k]));
            by_task.insert(
                self.task_names[k].to_string(),
                json!(self.accumulated_error_norm_by_task[k]),
            );
        }
        json!({
            "controller": self.controller,
            "max_abs_error": Value::Object(max_abs),
            "accumulated_error_norm": self.accumulated_error_norm,
            "accumulated_error_norm_by_task": Value::Object(by_task),
            "hierarchy_held_fraction": self.hierarchy_held_fraction,
            "max_loop_residual": self.max_loop_residual,
            "steps": self.steps,
            "max_abs_torque": self.max_abs_torque,
            "torque_limit": self.torque_limit,
            "faults_injected": self.faults_injected,
            "rejected_samples": self.rejected_samples,
        })
    }

    /// A few human-readable lines.
    pub fn summary(&self) -> String {
        let mut s = format!("controller: {}\n", self.controller);
        for (k, name) in self.task_names.iter().enumerate() {
            let axes: Vec<String> = self.max_abs_error[k]
                .iter()
                .map(|v| format!("{v:.4}"))
                .collect();
            s += &format!(
                "  {name:<6} max |error| = [{}] m, accumulated ‖e‖ = {:.4} m\n",
                axes.join(", "),
                self.accumulated_error_norm_by_task[k]
            );
        }
        s += &format!(
            "  accumulated error norm = {:.4} m (sum over {} samples of all tasks' ‖e‖)\n",
            self.accumulated_error_norm,
            self.steps + 1
        );
        s += &format!(
            "  hierarchy held (‖e_{}‖ ≤ ‖e_{}‖) at {:.1}% of samples\n",
            self.task_names.first().map_or("", |n| n.as_str()),
            self.task_names.last().map_or("", |n| n.as_str()),
            100.0 * self.hierarchy_held_fraction
        );
        s += &format!("  max loop residual = {:.3e} m\n", self.max_loop_residual);
        s
    }
}

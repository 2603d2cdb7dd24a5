//! One MPC re-plan (linearise + condense + solve) on states of the paper's closed-loop run,
//! with the hmpc solver and with Clarabel side by side, and the hmpc step for N_p = 5, 10, 20.
//!
//! `cargo bench -p hmpc --bench mpc`. Two patterns:
//! - `receding/*`: the 27 re-plans of the run in order (the controller re-linearises only the
//!   `N_e` new stages per plan, warm start from the shifted solution); time per run of 27;
//! - `cold/*`: one plan from scratch (all `N_p` stages linearised) at a mid-run state;
//! - `*/build/*`: the same without the solve (linearise + condense only).
//!
//! Before the criterion groups it prints, per re-plan of the receding run, the median and max
//! (each plan's best of several repeats, wall time: the minimum filters out other load) for
//! hmpc and for Clarabel in both forms, and the ratios.

use criterion::{criterion_group, criterion_main, Criterion};
use hmpc::mpc_run::{nominal_stages, ClarabelSolver, MpcController};
use hmpc::mpc_sparse::plan_clarabel_sparse;
use hmpc::scenario::{run, Scenario};
use hmpc_core::mpc::scorpio::{
    self, ScorpioMpc10, ScorpioMpc20, ScorpioMpc5, ScorpioSolver10, ScorpioSolver20, ScorpioSolver5,
};
use nalgebra::SVector;
use std::time::{Duration, Instant};

/// Repeats of the run per solver: the same for every solver, since a minimum over more repeats
/// is lower.
const REPEATS: usize = 30;

/// Each plan's best time (µs) over `reps` repeats of the run; `run(None)` resets,
/// `run(Some(k))` does plan `k`.
fn per_plan_us(reps: usize, plans: usize, mut run: impl FnMut(Option<usize>)) -> Vec<f64> {
    let mut best = vec![f64::INFINITY; plans];
    for _ in 0..reps {
        run(None);
        for (k, b) in best.iter_mut().enumerate() {
            let t0 = Instant::now();
            run(Some(k));
            *b = b.min(t0.elapsed().as_secs_f64() * 1e6);
        }
    }
    best
}

/// `(median, max, mean)` of `times`.
fn stats(times: &[f64]) -> (f64, f64, f64) {
    let mut v = times.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
    (v[v.len() / 2], v[v.len() - 1], mean)
}

fn print_stats(name: &str, times: &[f64]) -> (f64, f64, f64) {
    let (median, max, mean) = stats(times);
    println!("{name}: per re-plan median {median:.1} µs, max {max:.1} µs, mean {mean:.1} µs");
    (median, max, mean)
}

fn replan_states(scenario: &Scenario) -> Vec<(usize, SVector<f64, 16>)> {
    let mut mpc = MpcController::new(scorpio::paper_settings(), false, None).unwrap();
    let r = run(scenario, &mut mpc, &mut |_, _| {}).unwrap();
    r.samples
        .iter()
        .enumerate()
        .filter(|(i, _)| i % scorpio::EXECUTION_STEPS == 0 && *i < scenario.steps)
        .map(|(i, s)| {
            let mut x = SVector::<f64, 16>::zeros();
            for j in 0..8 {
                x[j] = s.q[j];
                x[8 + j] = s.qd[j];
            }
            (i, x)
        })
        .collect()
}

macro_rules! bench_np {
    ($c:expr, $name:expr, $mpc:ty, $solver:ty, $scenario:expr, $table:expr, $states:expr, $clarabel:expr) => {{
        let mut mpc = Box::new(<$mpc>::new(
            scorpio::paper_settings(),
            scorpio::paper_tasks().unwrap(),
        ));
        let mut solver = Box::new(<$solver>::new(scorpio::solver_settings()));
        let model = $scenario.model;
        let plans = $states.len();
        let hmpc_times = per_plan_us(REPEATS, plans, |k| match k {
            None => mpc.reset(),
            Some(k) => {
                let (i, x) = &$states[k];
                mpc.plan(&model, &$table, solver.as_mut(), *i, x).unwrap();
            }
        });
        let h = print_stats(&format!("hmpc np{}", $name), &hmpc_times);
        if $clarabel {
            let mut clarabel = ClarabelSolver { tolerance: 1e-8 };
            let condensed = per_plan_us(REPEATS, plans, |k| match k {
                None => mpc.reset(),
                Some(k) => {
                    let (i, x) = &$states[k];
                    mpc.plan(&model, &$table, &mut clarabel, *i, x).unwrap();
                }
            });
            let sparse = per_plan_us(REPEATS, plans, |k| match k {
                None => mpc.reset(),
                Some(k) => {
                    let (i, x) = &$states[k];
                    plan_clarabel_sparse(mpc.as_mut(), &model, &$table, *i, x, 1e-8).unwrap();
                }
            });
            let c = print_stats(&format!("clarabel-condensed np{}", $name), &condensed);
            let s = print_stats(&format!("clarabel-sparse np{}", $name), &sparse);
            println!(
                "np{}: clarabel-condensed/hmpc = {:.2}x (median), {:.2}x (mean); clarabel-sparse/hmpc = {:.2}x (median)",
                $name,
                c.0 / h.0,
                c.2 / h.2,
                s.0 / h.0
            );
        }
        $c.bench_function(&format!("receding/hmpc/np{}", $name), |b| {
            b.iter(|| {
                mpc.reset();
                for (i, x) in $states.iter() {
                    mpc.plan(&model, &$table, solver.as_mut(), *i, x).unwrap();
                }
            })
        });
        // Linearise + condense only (no solve): the part the solver does not own.
        $c.bench_function(&format!("receding/build/np{}", $name), |b| {
            b.iter(|| {
                mpc.reset();
                for (i, x) in $states.iter() {
                    mpc.build(&model, &$table, *i, x).unwrap();
                }
            })
        });
        let (mid, xm) = $states[$states.len() / 2];
        $c.bench_function(&format!("cold/build/np{}", $name), |b| {
            b.iter(|| {
                mpc.reset();
                mpc.build(&model, &$table, mid, &xm).unwrap();
            })
        });
        $c.bench_function(&format!("cold/hmpc/np{}", $name), |b| {
            b.iter(|| {
                mpc.reset();
                mpc.plan(&model, &$table, solver.as_mut(), mid, &xm)
                    .unwrap();
            })
        });
        if $clarabel {
            let mut clarabel = ClarabelSolver { tolerance: 1e-8 };
            $c.bench_function(&format!("receding/clarabel-condensed/np{}", $name), |b| {
                b.iter(|| {
                    mpc.reset();
                    for (i, x) in $states.iter() {
                        mpc.plan(&model, &$table, &mut clarabel, *i, x).unwrap();
                    }
                })
            });
            $c.bench_function(&format!("cold/clarabel-condensed/np{}", $name), |b| {
                b.iter(|| {
                    mpc.reset();
                    mpc.plan(&model, &$table, &mut clarabel, mid, &xm).unwrap();
                })
            });
            // Clarabel's other form: the states kept as variables (sparse KKT).
            $c.bench_function(&format!("receding/clarabel-sparse/np{}", $name), |b| {
                b.iter(|| {
                    mpc.reset();
                    for (i, x) in $states.iter() {
                        plan_clarabel_sparse(mpc.as_mut(), &model, &$table, *i, x, 1e-8).unwrap();
                    }
                })
            });
            $c.bench_function(&format!("cold/clarabel-sparse/np{}", $name), |b| {
                b.iter(|| {
                    mpc.reset();
                    plan_clarabel_sparse(mpc.as_mut(), &model, &$table, mid, &xm, 1e-8).unwrap();
                })
            });
        }
    }};
}

fn bench(c: &mut Criterion) {
    let scenario = Scenario::paper();
    let mut stages = nominal_stages(&scenario).unwrap();
    // Long enough for N_p = 20.
    let extra = nominal_for_horizon(&scenario, 20);
    if extra.len() > stages.len() {
        stages = extra;
    }
    let table = scenario.nominal_table(&stages);
    let states = replan_states(&scenario);
    bench_np!(
        c,
        10,
        ScorpioMpc10<f64>,
        ScorpioSolver10<f64>,
        scenario,
        table,
        states,
        true
    );
    bench_np!(
        c,
        5,
        ScorpioMpc5<f64>,
        ScorpioSolver5<f64>,
        scenario,
        table,
        states,
        false
    );
    bench_np!(
        c,
        20,
        ScorpioMpc20<f64>,
        ScorpioSolver20<f64>,
        scenario,
        table,
        states,
        false
    );
}

/// Nominal stages covering `N + np + 1` samples.
fn nominal_for_horizon(
    scenario: &Scenario,
    np: usize,
) -> Vec<hmpc_core::nominal::NominalStage<f64, 8, 4, 4, 2>> {
    let settings = hmpc_core::nominal::NominalSettings::with_period(scenario.dt);
    let mut g =
        hmpc_core::nominal::NominalGenerator::<f64, 8, 4, 4, 2>::new(scenario.q0, scenario.qd0);
    let mut stages = vec![hmpc_core::nominal::NominalStage::zeros(); scenario.steps + np + 1];
    g.fill_window(
        &scenario.model,
        &scenario.tasks,
        &scenario.trajectory,
        &settings,
        0,
        &mut stages,
    )
    .unwrap();
    stages
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .without_plots()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);

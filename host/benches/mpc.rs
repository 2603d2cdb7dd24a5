//! One MPC re-plan (linearise + condense + solve) on states of a closed-loop run, with the hmpc
//! solver and with Clarabel side by side: the paper's scenario (Scorpio, N_p = 5, 10, 20),
//! `scenarios/panda.toml` (the Panda, N_p = 10), and the two scenarios whose hierarchy
//! constraints bind (`scenarios/paper-binding.toml`, `scenarios/panda-binding.toml`).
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
use hmpc::mpc_run::{nominal_stages, CheckedSolver, ClarabelSolver, MpcController};
use hmpc::mpc_sparse::plan_clarabel_sparse;
use hmpc::robots::{panda_np10, KnownRobot};
use hmpc::run::run;
use hmpc::scenario::file::ScenarioFile;
use hmpc::scenario::{PaperScenario, Scenario};
use hmpc_core::mpc::scorpio::{self, np10, np20, np5};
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

/// The states the closed-loop run of layout `$l` on `$scenario` re-plans from.
macro_rules! replan_states {
    ($l:path, $scenario:expr) => {{
        use $l as l;
        let scenario = &$scenario;
        let mut mpc = MpcController::new(
            Box::new(l::Mpc::<f64>::new(scenario.mpc, scenario.tasks.clone())),
            CheckedSolver::new(
                Box::new(l::Solver::<f64>::new(scorpio::solver_settings())),
                false,
                None,
            ),
        );
        let r = run(scenario, &mut mpc, &mut |_, _| {}).unwrap();
        let ne = scenario.mpc.execution_steps;
        r.samples
            .iter()
            .enumerate()
            .filter(|(i, _)| i % ne == 0 && *i < scenario.steps)
            .map(|(i, s)| {
                let mut x = SVector::<f64, { l::NX }>::zeros();
                for j in 0..l::NQ {
                    x[j] = s.q[j];
                    x[l::NQ + j] = s.qd[j];
                }
                (i, x)
            })
            .collect::<Vec<_>>()
    }};
}

macro_rules! bench_np {
    ($c:expr, $name:expr, $l:path, $scenario:expr, $table:expr, $states:expr, $clarabel:expr) => {{
        use $l as l;
        let mut mpc = Box::new(l::Mpc::<f64>::new($scenario.mpc, $scenario.tasks.clone()));
        let mut solver = Box::new(l::Solver::<f64>::new(scorpio::solver_settings()));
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
    let scenario = PaperScenario::paper();
    // Long enough for N_p = 20.
    let stages = nominal_stages(&scenario, 20).unwrap();
    let table = scenario.nominal_table(&stages);
    let states = replan_states!(np10, scenario);
    bench_np!(c, 10, np10, scenario, table, states, true);
    bench_np!(c, 5, np5, scenario, table, states, false);
    bench_np!(c, 20, np20, scenario, table, states, false);

    let binding: PaperScenario = scenario_file("paper-binding");
    let stages = nominal_stages(&binding, np10::NP).unwrap();
    let table = binding.nominal_table(&stages);
    let states = replan_states!(np10, binding);
    bench_np!(c, "10-binding", np10, binding, table, states, true);

    for name in ["panda", "panda-binding"] {
        let panda: Scenario<
            panda_np10::Robot,
            { panda_np10::NQ },
            { panda_np10::NA },
            { panda_np10::NC },
            { panda_np10::K },
        > = scenario_file(name);
        let stages = nominal_stages(&panda, panda_np10::NP).unwrap();
        let table = panda.nominal_table(&stages);
        let states = replan_states!(panda_np10, panda);
        bench_np!(
            c,
            format!("10-{name}"),
            panda_np10,
            panda,
            table,
            states,
            true
        );
    }
}

/// `scenarios/{name}.toml`, for robot `R`.
fn scenario_file<
    R: KnownRobot<NQ, NA, NC>,
    const NQ: usize,
    const NA: usize,
    const NC: usize,
    const K: usize,
>(
    name: &str,
) -> Scenario<R, NQ, NA, NC, K> {
    let path = format!("{}/../scenarios/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    ScenarioFile::parse(&text, &path).unwrap().build().unwrap()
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

//! hmpc's QCQP solver against Clarabel on the same random problems, side by side.
//!
//! `cargo bench -p hmpc --bench qcqp`. Shapes: the MPC's condensed QCQP (80 variables,
//! 40 equalities, 160 bound rows, 10 rank-2 quadratic constraints) and a small one. Clarabel is
//! built fresh for every solve, as an MPC step would; hmpc solves from a cold start on a fresh
//! copy of the data through the run-time front (the same code the firmware runs with
//! compile-time sizes). Before the criterion groups it prints mean times (thread CPU time on
//! Linux, robust to other load on the machine), the ratio and the iterations per solve.

use criterion::{criterion_group, criterion_main, Criterion};
use hmpc::clarabel_ref::{reference_settings, solve_clarabel};
use hmpc::qcqp::random::{feasible, Rng, Shape};
use hmpc::qcqp::QcqpProblem;
use hmpc_core::qcqp::Settings;
use std::hint::black_box;
use std::time::{Duration, Instant};

const SMALL: Shape = Shape {
    n: 10,
    n_eq: 3,
    n_ineq: 4,
    bounds: true,
    n_quad: 2,
    rank: 2,
};

fn problems(shape: Shape, count: u64) -> Vec<QcqpProblem> {
    (0..count)
        .map(|seed| feasible(shape, &mut Rng::new(1000 + seed)))
        .collect()
}

/// CPU time of this thread (Linux `/proc/thread-self/schedstat`, nanoseconds), so that the
/// summary is not skewed by other processes on a loaded machine; `None` elsewhere.
fn thread_cpu_seconds() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// Mean time per solve (thread CPU time if available, else wall time) and mean iterations,
/// over all problems, `reps` rounds.
fn measure(problems: &[QcqpProblem], reps: usize, hmpc: bool) -> (f64, f64) {
    let settings = Settings::<f64>::default();
    let mut iterations = 0usize;
    let start = Instant::now();
    let cpu_start = thread_cpu_seconds();
    for _ in 0..reps {
        for p in problems {
            let r = if hmpc {
                p.solve_hmpc(&settings).expect("valid problem")
            } else {
                solve_clarabel(p, reference_settings(1e-8)).expect("valid problem")
            };
            iterations += r.iterations;
            black_box(&r.x);
        }
    }
    let solves = (reps * problems.len()) as f64;
    let elapsed = match (cpu_start, thread_cpu_seconds()) {
        (Some(a), Some(b)) => b - a,
        _ => start.elapsed().as_secs_f64(),
    };
    (elapsed / solves, iterations as f64 / solves)
}

fn summary(name: &str, problems: &[QcqpProblem], reps: usize) {
    let (t_h, it_h) = measure(problems, reps, true);
    let (t_c, it_c) = measure(problems, reps, false);
    println!(
        "{name}: hmpc {:.3} ms ({it_h:.1} it/solve), clarabel {:.3} ms ({it_c:.1} it/solve), clarabel/hmpc = {:.2}x",
        t_h * 1e3,
        t_c * 1e3,
        t_c / t_h
    );
}

fn bench(c: &mut Criterion) {
    let mpc = problems(Shape::MPC, 10);
    let small = problems(SMALL, 10);
    summary(
        "mpc-shape (80 var, 40 eq, 160 bounds, 10 rank-2 quadratic)",
        &mpc,
        5,
    );
    summary(
        "small (10 var, 3 eq, 4 ineq, 20 bounds, 2 rank-2 quadratic)",
        &small,
        50,
    );
    for (name, set) in [("mpc_shape", &mpc), ("small", &small)] {
        let mut group = c.benchmark_group(name);
        group
            .measurement_time(Duration::from_secs(4))
            .sample_size(10);
        let settings = Settings::<f64>::default();
        group.bench_function("hmpc_f64", |b| {
            b.iter(|| {
                for p in set.iter() {
                    black_box(p.solve_hmpc(&settings).expect("valid problem"));
                }
            })
        });
        let settings32 = Settings::<f32>::default();
        group.bench_function("hmpc_f32", |b| {
            b.iter(|| {
                for p in set.iter() {
                    black_box(p.solve_hmpc(&settings32).expect("valid problem"));
                }
            })
        });
        group.bench_function("clarabel", |b| {
            b.iter(|| {
                for p in set.iter() {
                    black_box(solve_clarabel(p, reference_settings(1e-8)).expect("valid problem"));
                }
            })
        });
        group.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = bench
}
criterion_main!(benches);

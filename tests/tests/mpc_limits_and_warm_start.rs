//! Two behaviours of the MPC that no other test pins: the torque limit's bounds on `δΓ`
//! (`−limit − Γᵈ ≤ δΓ ≤ limit − Γᵈ`), which the closed loop must hold exactly, and the warm
//! start, the previous solution shifted by the samples that passed.

use hmpc::mpc_run::{nominal_stages, PaperMpcController};
use hmpc::run::run;
use hmpc::scenario::Scenario;
use hmpc_core::mpc::scorpio::{self, np10, ScorpioMpc10, ScorpioSolver10};

use crate::common::{nominal_state, perturbation};

/// Largest |Γ_j| over the run's samples.
fn peak_torque(run: &hmpc::run::Run) -> f64 {
    run.samples
        .iter()
        .flat_map(|s| s.gamma.iter())
        .fold(0.0f64, |m, g| m.max(g.abs()))
}

#[test]
fn torque_limit_bounds_the_plan_and_the_closed_loop_holds_it() {
    let scenario = Scenario::paper();
    let mut unlimited = PaperMpcController::paper(scorpio::paper_settings(), false, None).unwrap();
    let free = run(&scenario, &mut unlimited, &mut |_, _| {}).unwrap();
    let peak = peak_torque(&free);

    // A limit that binds: 80 % of the unlimited peak.
    let limit = 0.8 * peak;
    let mut settings = scorpio::paper_settings();
    settings.torque_limit = Some(nalgebra::SVector::repeat(limit));

    // The bounds of one plan are −limit − Γᵈ and limit − Γᵈ, stage by stage.
    let stages = nominal_stages(&scenario, scenario.horizon).unwrap();
    let table = scenario.nominal_table(&stages);
    let mut mpc = Box::new(ScorpioMpc10::new(settings, scorpio::paper_tasks().unwrap()));
    let index = 30;
    mpc.build(
        &scenario.model,
        &table,
        index,
        &nominal_state(&stages, index),
    )
    .unwrap();
    for i in 0..np10::NP {
        for a in 0..np10::NA {
            let nominal = stages[index + i].gamma[a];
            let column = i * np10::NV + a;
            assert_eq!(
                mpc.qcqp.lower[column],
                -limit - nominal,
                "stage {i} joint {a}"
            );
            assert_eq!(
                mpc.qcqp.upper[column],
                limit - nominal,
                "stage {i} joint {a}"
            );
        }
    }

    // In closed loop every planned torque respects it (no step falls back to the WBC, which
    // has no limit).
    let mut limited = PaperMpcController::paper(settings, false, None).unwrap();
    let held = run(&scenario, &mut limited, &mut |_, _| {}).unwrap();
    assert_eq!(limited.fallback_steps, 0);
    let worst = peak_torque(&held);
    println!("unlimited peak {peak:.3} N m; limit {limit:.3}; limited run's peak {worst:.6}");
    assert!(worst <= limit * (1.0 + 1e-9), "{worst} > {limit}");
    assert!(
        worst >= 0.999 * limit,
        "the limit binds: {worst} vs {limit}"
    );
}

#[test]
fn the_warm_start_is_the_last_solution_shifted() {
    let scenario = Scenario::paper();
    let stages = nominal_stages(&scenario, scenario.horizon).unwrap();
    let table = scenario.nominal_table(&stages);
    let mut mpc = Box::new(ScorpioMpc10::new(
        scorpio::paper_settings(),
        scorpio::paper_tasks().unwrap(),
    ));
    let mut solver = Box::new(ScorpioSolver10::<f64>::new(scorpio::solver_settings()));
    let x = nominal_state(&stages, 30) + perturbation(1.0);
    mpc.plan(&scenario.model, &table, solver.as_mut(), 30, &x)
        .unwrap();
    let solution = mpc.solution;
    assert!(solution.amax() > 0.0);
    // Three samples later: stage i of the warm start is stage i + 3 of the solution, the last
    // stages repeat the old horizon's last input, the slack is carried.
    let shift = 3;
    let x = nominal_state(&stages, 30 + shift) + perturbation(1.0);
    mpc.build(&scenario.model, &table, 30 + shift, &x).unwrap();
    let warm = mpc.linearisation_point();
    for i in 0..np10::NP {
        let from = (i + shift).min(np10::NP - 1);
        for c in 0..np10::NV {
            assert_eq!(
                warm[i * np10::NV + c],
                solution[from * np10::NV + c],
                "stage {i}"
            );
        }
    }
    assert_eq!(warm[np10::NZ - 1], solution[np10::NZ - 1]);
}

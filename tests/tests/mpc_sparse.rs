//! The sparse (states kept) form of the horizon QCQP is the same problem as the condensed one:
//! Clarabel on the sparse form gives the plan `z` hmpc finds on the condensed form, for both cost forms, with a non-zero hierarchy
//! linearisation point, and with joint-velocity limits.

use hmpc::clarabel_ref::{reference_settings, solve_clarabel};
use hmpc::mpc_run::{nominal_stages, to_problem};
use hmpc::mpc_sparse::sparse_problem;
use hmpc::scenario::Scenario;
use hmpc_core::linearise::CostForm;
use hmpc_core::mpc::condense::{condense, CondenseWorkspace, HorizonQcqp};
use hmpc_core::mpc::controller::{Mpc, MpcSettings};
use hmpc_core::mpc::nominal_table::NominalTable;
use hmpc_core::mpc::scorpio::{self, NA, NC, NQ, NRH, NT, NU, NX};
use hmpc_core::qcqp::{Settings, Status};
use nalgebra::SVector;

/// `N_p = 10`, force eliminated, `NG` general rows (0, or 160 with velocity limits).
type Mpc10<const NG: usize> = Mpc<f64, NQ, NA, NC, NX, NU, NA, 0, NT, 2, 10, 41, 0, NG, 9, NRH, 18>;

fn state(
    stages: &[hmpc_core::nominal::NominalStage<f64, 8, 4, 4, 2>],
    i: usize,
) -> SVector<f64, 16> {
    let mut x = SVector::<f64, 16>::zeros();
    let dq = [0.02, 0.015, -0.015, 0.015, -0.01, 0.02, -0.02, 0.02];
    for j in 0..8 {
        x[j] = stages[i].q[j] + 0.5 * dq[j];
        x[8 + j] = stages[i].qd[j] + 2.5 * dq[j];
    }
    x
}

/// Builds the plan at `index`, condenses it at `point`, solves both forms with Clarabel and
/// returns the largest difference in `z` (relative to `1 + ‖z‖∞`) and of the condensed cost.
fn compare<const NG: usize>(
    settings: MpcSettings<f64, NT>,
    index: usize,
    point: &SVector<f64, 41>,
) -> (f64, f64) {
    let scenario = Scenario::paper();
    let stages = nominal_stages(&scenario).unwrap();
    let table = NominalTable {
        stages: &stages,
        tasks: &scenario.tasks,
        trajectory: &scenario.trajectory,
        t0: 0.0,
        dt: scenario.dt,
    };
    let mut mpc: Box<Mpc10<NG>> = Box::new(Mpc::new(settings, scorpio::paper_tasks().unwrap()));
    mpc.build(&scenario.model, &table, index, &state(&stages, index))
        .unwrap();
    let mut ws = Box::new(CondenseWorkspace::new());
    let mut qcqp: Box<HorizonQcqp<f64, 41, 0, NG, 9, NRH, 18>> = Box::new(HorizonQcqp::zeros());
    let lin = &settings.linearisation;
    condense(
        &settings.condense,
        &lin.tasks,
        &mpc.horizon,
        point,
        &mut ws,
        &mut qcqp,
    )
    .unwrap();
    let sparse = sparse_problem(&settings.condense, &lin.tasks, &mpc.horizon, &qcqp, point);
    assert_eq!(sparse.n, 41 + 10 * 16);
    assert_eq!(sparse.quadratic.len(), qcqp.active_hierarchy);
    // The condensed plan by Clarabel, or by hmpc (checked against Clarabel in `mpc_paper`)
    // where Clarabel stops at `almost_solved` (the paper cost form at 1e-9).
    let condensed = to_problem(&*qcqp);
    let mut dense = solve_clarabel(&condensed, reference_settings(1e-9)).unwrap();
    if dense.status != Status::Solved {
        dense = condensed.solve_hmpc(&Settings::<f64>::default()).unwrap();
    }
    let lifted = solve_clarabel(&sparse, reference_settings(1e-9)).unwrap();
    assert_eq!(dense.status, Status::Solved, "condensed");
    assert_eq!(lifted.status, Status::Solved, "sparse");
    let scale = 1.0 + dense.x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let dz = (0..41).fold(0.0f64, |m, i| m.max((dense.x[i] - lifted.x[i]).abs())) / scale;
    let z_dense = SVector::<f64, 41>::from_column_slice(&dense.x);
    let z_sparse = SVector::<f64, 41>::from_column_slice(&lifted.x[..41]);
    let (c_dense, c_sparse) = (qcqp.cost(&z_dense), qcqp.cost(&z_sparse));
    (dz, (c_dense - c_sparse).abs() / c_dense.abs().max(1e-12))
}

fn nonzero_point() -> SVector<f64, 41> {
    SVector::from_fn(|i, _| {
        if i < 40 {
            0.05 * ((i as f64) * 0.7).sin()
        } else {
            0.0
        }
    })
}

#[test]
fn sparse_form_gives_the_condensed_plan() {
    for index in [0, 30, 60] {
        for point in [SVector::zeros(), nonzero_point()] {
            let (dz, dc) = compare::<0>(scorpio::paper_settings(), index, &point);
            assert!(dz < 1e-6, "index {index}: z differs by {dz:e}");
            assert!(dc < 1e-7, "index {index}: cost differs by {dc:e}");
        }
    }
}

#[test]
fn sparse_form_gives_the_condensed_plan_with_the_paper_cost_form() {
    let mut settings = scorpio::paper_settings::<f64>();
    settings.linearisation.cost_form = CostForm::Paper;
    let (dz, dc) = compare::<0>(settings, 30, &nonzero_point());
    assert!(dz < 1e-6, "z differs by {dz:e}");
    assert!(dc < 1e-7, "cost differs by {dc:e}");
}

#[test]
fn sparse_form_gives_the_condensed_plan_with_velocity_limits() {
    let mut settings = scorpio::paper_settings::<f64>();
    // Tight enough to be active somewhere along the horizon at mid-run.
    settings.condense.velocity_limit = Some(0.3);
    let (dz, dc) = compare::<160>(settings, 30, &SVector::zeros());
    assert!(dz < 1e-6, "z differs by {dz:e}");
    assert!(dc < 1e-7, "cost differs by {dc:e}");
}

#[test]
fn clarabel_sparse_re_plan_matches_the_hmpc_re_plan() {
    use hmpc::mpc_sparse::plan_clarabel_sparse;
    use hmpc_core::mpc::scorpio::{ScorpioMpc10, ScorpioSolver10};
    let scenario = Scenario::paper();
    let stages = nominal_stages(&scenario).unwrap();
    let table = NominalTable {
        stages: &stages,
        tasks: &scenario.tasks,
        trajectory: &scenario.trajectory,
        t0: 0.0,
        dt: scenario.dt,
    };
    let settings = scorpio::paper_settings();
    let mut mpc = Box::new(ScorpioMpc10::new(settings, scorpio::paper_tasks().unwrap()));
    let mut solver = Box::new(ScorpioSolver10::<f64>::new(Settings::default()));
    let model = scenario.model;
    mpc.plan(&model, &table, solver.as_mut(), 0, &state(&stages, 0))
        .unwrap();
    // The second plan is linearised at the shifted first solution (z̄ ≠ 0).
    let x3 = state(&stages, 3);
    let sparse = plan_clarabel_sparse(mpc.as_mut(), &model, &table, 3, &x3, 1e-9).unwrap();
    assert!(mpc.linearisation_point().norm() > 0.0);
    let ours = mpc.plan(&model, &table, solver.as_mut(), 3, &x3).unwrap();
    assert_eq!(sparse.status, Status::Solved);
    assert_eq!(ours.status, Status::Solved);
    let scale = 1.0 + mpc.solution.amax();
    let dz = (0..41).fold(0.0f64, |m, i| m.max((sparse.x[i] - mpc.solution[i]).abs())) / scale;
    assert!(dz < 1e-6, "z differs by {dz:e}");
}

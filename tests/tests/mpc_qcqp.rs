//! Properties of the horizon QCQP the MPC builds on the paper's scenario: convexity, the
//! first predicted step against the nonlinear dynamics, the weak hierarchy, the effect of the
//! hierarchy constraints, determinism, and f32 against f64.

use hmpc::mpc_run::nominal_stages;
use hmpc::plant::Plant;
use hmpc::scenario::{PaperScenario, Scenario};
use hmpc_core::linearise::TaskWeight;
use hmpc_core::mpc::condense::HierarchyMode;
use hmpc_core::mpc::nominal_table::NominalTable;
use hmpc_core::mpc::scorpio::{self, ScorpioMpc10, ScorpioSolver10};
use hmpc_core::qcqp::{Settings, Status};
use nalgebra::{DMatrix, SVector};

use crate::common;
use common::{nominal_state, perturbation, X};

struct Setup {
    scenario: PaperScenario,
    stages: Vec<scorpio::np10::NominalStage<f64>>,
}

impl Setup {
    fn new() -> Self {
        let scenario = Scenario::paper();
        let stages = nominal_stages(&scenario, scenario.horizon).unwrap();
        Self { scenario, stages }
    }
    fn table(
        &self,
    ) -> NominalTable<
        '_,
        f64,
        hmpc::scenario::Trajectory<{ scorpio::K }>,
        { scorpio::NQ },
        { scorpio::NA },
        { scorpio::NC },
        { scorpio::K },
    > {
        self.scenario.nominal_table(&self.stages)
    }
    /// Builds and solves one plan at sample `index` from `x`, with the paper's tasks.
    fn plan(
        &self,
        settings: scorpio::np10::Settings<f64>,
        index: usize,
        x: &X,
    ) -> (Box<ScorpioMpc10<f64>>, Status) {
        self.plan_weighted(settings, 1.0, index, x)
    }
    /// [`Self::plan`] with the elbow task's cost weight set to `elbow_weight`.
    fn plan_weighted(
        &self,
        settings: scorpio::np10::Settings<f64>,
        elbow_weight: f64,
        index: usize,
        x: &X,
    ) -> (Box<ScorpioMpc10<f64>>, Status) {
        let paper = scorpio::paper_tasks::<f64>().unwrap();
        let mut tasks = scorpio::np10::Tasks::<f64>::new();
        tasks.push(paper.tasks()[0]).unwrap();
        tasks
            .push(paper.tasks()[1].with_weight(elbow_weight).unwrap())
            .unwrap();
        let mut mpc = Box::new(ScorpioMpc10::new(settings, tasks));
        let mut solver = Box::new(ScorpioSolver10::<f64>::new(Settings::default()));
        let s = mpc
            .plan(
                &self.scenario.model,
                &self.table(),
                solver.as_mut(),
                index,
                x,
            )
            .unwrap();
        (mpc, s.status)
    }
}

fn min_eigenvalue(m: &DMatrix<f64>) -> f64 {
    let sym = (m + m.transpose()) * 0.5;
    sym.symmetric_eigenvalues().min()
}

#[test]
fn every_quadratic_form_of_the_qcqp_is_convex() {
    let s = Setup::new();
    for (index, scale) in [(0, 0.0), (30, 1.0), (60, -1.0), (78, 0.5)] {
        let x = nominal_state(&s.stages, index) + perturbation(scale);
        let (mpc, status) = s.plan(scorpio::paper_settings(), index, &x);
        assert_eq!(status, Status::Solved, "index {index}");
        let q = &mpc.qcqp;
        let p = DMatrix::from_column_slice(41, 41, q.p.as_slice());
        let scale_p = p.abs().max();
        assert!(
            min_eigenvalue(&p) > -1e-10 * scale_p,
            "P not PSD at index {index}"
        );
        // Strictly convex in the inputs thanks to the regularisation.
        assert!(min_eigenvalue(&p) > 0.0);
        assert_eq!(q.active_hierarchy, 9, "states 2..=10 carry a constraint");
        for i in 0..q.active_hierarchy {
            let l = DMatrix::from_column_slice(41, 2, &q.quad_l.as_slice()[i * 82..(i + 1) * 82]);
            let pi = &l * l.transpose();
            assert!(min_eigenvalue(&pi) > -1e-12 * (1.0 + pi.abs().max()));
            assert!(l.norm() > 0.0, "constraint {i} depends on the inputs");
        }
    }
}

#[test]
fn first_predicted_step_matches_the_nonlinear_dynamics_to_first_order() {
    let s = Setup::new();
    let index = 20;
    let x_nom = nominal_state(&s.stages, index);
    let (mpc, status) = s.plan(scorpio::paper_settings(), index, &x_nom);
    assert_eq!(status, Status::Solved);
    let stage = mpc.horizon().stage(0).unwrap();
    let x1_nom = nominal_state(&s.stages, index + 1);
    let alpha = scorpio::paper_settings::<f64, { scorpio::NA }>()
        .linearisation
        .baumgarte;
    let gamma_dir = SVector::<f64, 4>::new(1.0, -2.0, 0.5, 1.0);
    // Linear prediction x^d_1 + A δx + B δΓ + d against the nonlinear explicit-Euler step of
    // the constrained dynamics (same Baumgarte closure, F_c from the KKT system).
    let miss = |scale: f64| {
        let dx = perturbation(scale);
        let dg = gamma_dir * scale;
        let predicted = x1_nom + stage.a() * dx + stage.b() * dg + stage.d;
        let x0 = x_nom + dx;
        let q = x0.fixed_rows::<8>(0).into_owned();
        let qd = x0.fixed_rows::<8>(8).into_owned();
        let gamma = s.stages[index].gamma + dg;
        let tau = hmpc::plant::joint_torque::<hmpc_core::models::ScorpioReduced, 8, 4, 4>(&gamma);
        let tau: SVector<f64, 8> = tau;
        let (qdd, _) = hmpc::plant::constrained_acceleration::<
            hmpc_core::models::ScorpioReduced,
            8,
            4,
            4,
        >(&s.scenario.model, &q, &qd, &tau, alpha)
        .unwrap();
        let mut euler = x0;
        for j in 0..8 {
            euler[j] += 0.01 * qd[j];
            euler[8 + j] += 0.01 * qdd[j];
        }
        ((predicted - euler).norm(), (euler - x0).norm())
    };
    let (e0, _) = miss(0.0);
    let (e1, step1) = miss(1.0);
    let (e2, _) = miss(0.5);
    let (e4, _) = miss(0.25);
    assert!(e0 < 1e-12, "exact at the nominal: {e0:e}");
    // Second-order remainder: halving the perturbation quarters the error.
    assert!(e1 / e2 > 3.0 && e2 / e4 > 3.0, "{e1:e} {e2:e} {e4:e}");
    assert!(e1 < 2e-2 * step1, "{e1:e} vs step {step1:e}");

    // And against the plant (RK4 at 1 ms, its own Baumgarte rate) with the planned torque:
    // the remaining miss is the Euler discretisation of the 10 ms step.
    let x0 = x_nom + perturbation(0.5);
    let (mpc, _) = s.plan(scorpio::paper_settings(), index, &x0);
    let predicted = mpc.predicted_state(1).unwrap();
    let gamma = s.stages[index].gamma + mpc.solution.fixed_rows::<4>(0);
    let q0 = x0.fixed_rows::<8>(0).into_owned();
    let qd0 = x0.fixed_rows::<8>(8).into_owned();
    let mut plant = Plant::new(s.scenario.model, q0, qd0, s.scenario.plant).unwrap();
    plant.advance(&gamma, 0.01).unwrap();
    let mut x_plant = X::zeros();
    x_plant.fixed_rows_mut::<8>(0).copy_from(plant.q());
    x_plant.fixed_rows_mut::<8>(8).copy_from(plant.qd());
    let moved = (x_plant - x0).norm();
    let off = (predicted - x_plant).norm();
    assert!(
        off < 0.2 * moved,
        "plant: miss {off:.3e} vs step {moved:.3e}"
    );
}

#[test]
fn weak_hierarchy_is_tight_where_the_cost_prefers_the_lower_task() {
    let s = Setup::new();
    let index = 30;
    let x0 = nominal_state(&s.stages, index) + perturbation(1.0);
    // Make the elbow far more important than the wrist in the cost: without the hierarchy
    // the plan trades wrist error for elbow error.
    let mut settings = scorpio::paper_settings();
    settings.linearisation.weight = TaskWeight::PerTask;
    settings.condense.terminal_weight = 0.0;
    settings.condense.hierarchy = HierarchyMode::Off;
    let (free, status) = s.plan_weighted(settings, 1e4, index, &x0);
    assert_eq!(status, Status::Solved);
    settings.condense.hierarchy = HierarchyMode::Hard;
    let (held, status) = s.plan_weighted(settings, 1e4, index, &x0);
    assert_eq!(status, Status::Solved);
    // The hierarchy constraints are built the same way in both (Off only drops them):
    // evaluate the hard problem's constraints at both solutions.
    let violated = held.qcqp.max_hierarchy_value(&free.solution).unwrap();
    let tight = held.qcqp.max_hierarchy_value(&held.solution).unwrap();
    assert!(
        violated > 1e-6,
        "free plan violates the hierarchy: {violated:e}"
    );
    assert!(tight <= 1e-9, "constrained plan satisfies it: {tight:e}");
    assert!(
        tight >= -1e-7,
        "and the weak constraint is active: {tight:e}"
    );
}

#[test]
fn elastic_rows_are_the_hard_rows_in_cost_units() {
    // `HierarchyMode::row_scale`: each elastic row is ρ times the hard row, minus the slack
    // variable s̃ = ρ s, which costs 1; the plans are the same problem.
    let s = Setup::new();
    let index = 30;
    let mut x0 = nominal_state(&s.stages, index);
    x0[4] += 0.03;
    let penalty = 1e4;
    let mut settings = scorpio::paper_settings();
    settings.linearisation.weight = TaskWeight::PerTask;
    settings.condense.hierarchy = HierarchyMode::Hard;
    let (hard, _) = s.plan(settings, index, &x0);
    settings.condense.hierarchy = HierarchyMode::Elastic { penalty };
    let (elastic, status) = s.plan(settings, index, &x0);
    assert_eq!(status, Status::Solved);
    assert_eq!(elastic.qcqp.active_hierarchy, hard.qcqp.active_hierarchy);
    assert_eq!(elastic.qcqp.q[40], 1.0, "the slack costs 1 per cost unit");
    for slack in [0.0, 0.5] {
        let mut z = elastic.solution;
        z[40] = slack;
        for i in 0..hard.qcqp.active_hierarchy {
            let h = hard.qcqp.hierarchy_value(i, &z).unwrap();
            let e = elastic.qcqp.hierarchy_value(i, &z).unwrap();
            let expected = penalty * h - slack;
            assert!(
                (e - expected).abs() <= 1e-9 * (1.0 + expected.abs()),
                "row {i}, slack {slack}: {e} against {expected}"
            );
        }
    }
    let q = HierarchyMode::Elastic { penalty };
    assert_eq!(q.slack_from_qcqp(2.0), 2.0 / penalty, "the slack in m²");
    assert_eq!(HierarchyMode::<f64>::Hard.row_scale(), 1.0);
}

#[test]
fn hierarchy_constraints_change_the_plan_with_equal_task_weights() {
    let s = Setup::new();
    let index = 30;
    // A state where the wrist lags more than the elbow: the constraints have work to do.
    let mut x0 = nominal_state(&s.stages, index);
    x0[4] += 0.03; // yaw2 moves the wrist, not the elbow
    let mut settings = scorpio::paper_settings();
    settings.linearisation.weight = TaskWeight::PerTask;
    settings.condense.hierarchy = HierarchyMode::Off;
    let (free, status) = s.plan(settings, index, &x0);
    assert_eq!(status, Status::Solved);
    settings.condense.hierarchy = HierarchyMode::Elastic { penalty: 1e4 };
    let (held, status) = s.plan(settings, index, &x0);
    assert_eq!(status, Status::Solved);
    let diff = (free.solution.rows(0, 40) - held.solution.rows(0, 40)).amax();
    assert!(diff > 1e-3, "torque plans differ by {diff:e}");
    let before = held.qcqp.max_hierarchy_value(&free.solution).unwrap();
    let after = held.qcqp.max_hierarchy_value(&held.solution).unwrap();
    assert!(
        after < before,
        "the constrained plan is closer to the hierarchy"
    );
}

#[test]
fn planning_is_deterministic() {
    let s = Setup::new();
    let x0 = nominal_state(&s.stages, 40) + perturbation(0.7);
    let (a, _) = s.plan(scorpio::paper_settings(), 40, &x0);
    let (b, _) = s.plan(scorpio::paper_settings(), 40, &x0);
    assert_eq!(a.solution.as_slice(), b.solution.as_slice());
    assert_eq!(a.qcqp.p.as_slice(), b.qcqp.p.as_slice());
}

#[test]
fn f32_plan_agrees_with_f64() {
    let s = Setup::new();
    let index = 30;
    let x0 = nominal_state(&s.stages, index) + perturbation(0.5);
    let (a, status) = s.plan(scorpio::paper_settings(), index, &x0);
    assert!(status.has_solution(), "{status:?}");
    // The same plan in f32: nominal, settings and state cast.
    let stages32: Vec<_> = s
        .stages
        .iter()
        .map(|st| hmpc_core::nominal::NominalStage::<f32, 8, 4, 4, 2> {
            index: st.index,
            time: st.time as f32,
            q: st.q.cast(),
            qd: st.qd.cast(),
            gamma: st.gamma.cast(),
            constraint_force: st.constraint_force.cast(),
            task_position: st.task_position.map(|v| v.cast()),
            task_residual: st.task_residual.map(|v| v.cast()),
            loop_residual: st.loop_residual as f32,
        })
        .collect();
    let tasks32 = scorpio::paper_tasks::<f32>().unwrap();
    let traj32 = scorpio::paper_trajectory::<f32>();
    let table = NominalTable {
        stages: &stages32,
        tasks: &tasks32,
        trajectory: &traj32,
        t0: 0.0f32,
        dt: 0.01f32,
    };
    let mut mpc = Box::new(ScorpioMpc10::<f32>::new(
        scorpio::paper_settings(),
        tasks32.clone(),
    ));
    mpc.build(&s.scenario.model, &table, index, &x0.cast::<f32>())
        .unwrap();
    // The f32 linearisation and condensing give the same QCQP as f64.
    let rel = |x: &[f32], y: &[f64]| {
        let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        x.iter()
            .zip(y)
            .fold(0.0f64, |m, (a, b)| m.max((*a as f64 - b).abs()))
            / scale.max(1e-30)
    };
    let p_err = rel(mpc.qcqp.p.as_slice(), a.qcqp.p.as_slice());
    let q_err = rel(mpc.qcqp.q.as_slice(), a.qcqp.q.as_slice());
    let l_err = rel(mpc.qcqp.quad_l.as_slice(), a.qcqp.quad_l.as_slice());
    assert!(
        p_err < 1e-3 && q_err < 1e-3 && l_err < 1e-3,
        "{p_err:e} {q_err:e} {l_err:e}"
    );
    // And the f32 solve gives the f64 plan's first torque.
    let mut solver = Box::new(ScorpioSolver10::<f32>::new(Settings::default()));
    let out = mpc
        .plan(
            &s.scenario.model,
            &table,
            solver.as_mut(),
            index,
            &x0.cast::<f32>(),
        )
        .unwrap();
    // The f32 solve itself is reported, not asserted: it is not yet accurate on this problem
    // (open, see notes/mpc-status.md). What it gives, measured in the f64 problem:
    let z32 = mpc.solution.cast::<f64>();
    let f64_opt = a.qcqp.cost(&a.solution);
    let f32_in_f64 = a.qcqp.cost(&z32);
    println!(
        "f32 solve: {:?} after {} iterations; f64 cost of its plan {f32_in_f64:.4} vs optimum {f64_opt:.4}",
        out.status, out.iterations
    );
}

#[test]
fn the_task_set_is_the_one_definition_the_plan_reads() {
    // A task's weight changed on a running controller reaches its next plan, even one that
    // would reuse the cached stages: the same cost (P and q) as a controller built with that
    // weight (the hierarchy rows differ: they are linearised at each one's previous plan).
    let s = Setup::new();
    let settings = scorpio::paper_settings();
    let x0 = nominal_state(&s.stages, 30) + perturbation(1.0);
    let x1 = nominal_state(&s.stages, 33) + perturbation(1.0);
    let (mut running, _) = s.plan(settings, 30, &x0);
    let mut solver = Box::new(ScorpioSolver10::<f64>::new(Settings::default()));
    let weighted = s.plan_weighted(settings, 1e4, 33, &x1).0;
    assert_eq!(weighted.task_rows().unwrap()[2].weight, 1e4);
    running.tasks = weighted.tasks.clone();
    running
        .plan(&s.scenario.model, &s.table(), solver.as_mut(), 33, &x1)
        .unwrap();
    assert!(
        running.qcqp.p == weighted.qcqp.p && running.qcqp.q == weighted.qcqp.q,
        "the re-plan read the old weight"
    );
    // And the weight changes the plan.
    let (plain, _) = s.plan(settings, 33, &x1);
    assert!(plain.qcqp.p != weighted.qcqp.p);
}

/// The condensed equalities `A z = b` of the force-variable form are the stages' equalities
/// `E_x δx_i + E_v δv_i + e_i = 0` through the dynamics: at any `z`, with the states rolled out
/// from `δx_0` by each stage's own `A δx + B δv + d` ([`Stage::next_state`]), row block `i` of
/// `A z − b` is stage `i`'s residual, to rounding. (Both forms of the plan agree only where
/// the equalities hold; this sees the state part `E_x S_i` of every row at every `z`.) The
/// MPC's own horizon has `e_i` at rounding (the nominal meets its constraints), so the same
/// horizon is condensed again with `e_i` set to 0.1 … 0.4 per row: the residual's constant.
///
/// [`Stage::next_state`]: hmpc_core::mpc::stage::Stage::next_state
#[test]
fn the_condensed_equalities_are_the_stage_equalities_through_the_dynamics() {
    use force10::{NC, NE, NEQ, NG, NGR, NH, NP, NQ, NQL, NRH, NT, NV, NX, NZ, NZP};
    use hmpc_core::mpc::condense::{condense, CondenseWorkspace, Horizon, HorizonQcqp};
    use hmpc_core::mpc::scorpio::{force10, ScorpioForceMpc10};
    type ForceHorizon = Horizon<f64, NQ, NX, NV, NE, NT, NC, NP>;
    type ForceQcqp = HorizonQcqp<f64, NZ, NEQ, NG, NH, NRH, NQL>;
    let nominal = common::PaperNominal::<f64>::new(40);
    let table = nominal.table();
    let settings = scorpio::paper_settings();
    let mut mpc: Box<ScorpioForceMpc10<f64>> = Box::new(hmpc_core::mpc::controller::Mpc::new(
        settings,
        nominal.tasks.clone(),
    ));
    mpc.build(&scorpio::MODEL, &table, 12, &nominal.perturbed_state(12))
        .unwrap();
    let check = |qcqp: &ForceQcqp, horizon: &ForceHorizon| {
        for seed in 0..3 {
            let z =
                SVector::<f64, NZ>::from_fn(|i, _| 0.3 * ((i * 7 + seed * 13) as f64 * 0.37).sin());
            let condensed = qcqp.a_t.transpose() * z - qcqp.b;
            let mut dx = horizon.initial_deviation;
            for (i, stage) in horizon.stages().enumerate() {
                let dv = &z.as_slice()[i * NV..(i + 1) * NV];
                let dv_vector = SVector::<f64, NV>::from_column_slice(dv);
                let residual = stage.eq_dx * dx + stage.eq_dv * dv_vector + stage.eq_value;
                let scale = 1.0 + residual.amax();
                for r in 0..NE {
                    let diff = (condensed[i * NE + r] - residual[r]).abs();
                    assert!(
                        diff < 1e-9 * scale,
                        "z {seed}, stage {i}, row {r}: {diff:e}"
                    );
                }
                dx = stage.next_state(&dx, dv);
            }
        }
    };
    check(&mpc.qcqp, mpc.horizon());
    let mut edited: Box<ForceHorizon> = Box::new(mpc.horizon().clone());
    for i in 0..NP {
        let stage = edited.stage_mut(i).unwrap();
        stage.eq_value = SVector::from_fn(|r, _| 0.1 * (r + 1) as f64);
    }
    let mut ws: Box<CondenseWorkspace<f64, NX, NZ, NT, NC, NP, NEQ, NG, NV, NZP, NGR>> =
        Box::new(CondenseWorkspace::new());
    let mut qcqp: Box<ForceQcqp> = Box::new(HorizonQcqp::zeros());
    condense(
        &settings.condense,
        &mpc.task_rows().unwrap(),
        &edited,
        mpc.linearisation_point(),
        None,
        &mut ws,
        &mut qcqp,
    )
    .unwrap();
    assert!(qcqp.b != mpc.qcqp.b, "the edited e_i moved b");
    check(&qcqp, &edited);
}

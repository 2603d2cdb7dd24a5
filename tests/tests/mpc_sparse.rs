//! The sparse (states kept) form of the horizon QCQP is the same problem as the condensed one:
//! the same solver gives the same plan `z` on both, and Clarabel on the sparse form reaches the
//! same cost, for both cost forms, with a non-zero hierarchy linearisation point, and with
//! joint-velocity limits; and the condensed cost is the sparse one through the dynamics at
//! every `z`, to rounding.

use hmpc::clarabel_ref::{reference_settings, solve_clarabel};
use hmpc::mpc_run::{nominal_stages, to_problem};
use hmpc::mpc_sparse::{sparse_problem, SparseForm};
use hmpc::qcqp::QcqpProblem;
use hmpc::scenario::Scenario;
use hmpc_core::linearise::{CostForm, TaskWeight};
use hmpc_core::mpc::condense::{condense, CondenseWorkspace, HorizonQcqp};
use hmpc_core::mpc::controller::{Mpc, MpcSettings};
use hmpc_core::mpc::scorpio::{self, np10, NA, NC, NQ, NRH, NT, NU, NX};
use hmpc_core::qcqp::{Settings, Status};
use nalgebra::{DMatrix, DVector, SVector};

use crate::common;

hmpc_core::mpc_types! {
    /// The paper's controller with the velocity limits as QCQP rows.
    mod velocity10 {
        robot: hmpc_core::models::ScorpioReduced,
        horizon: 10,
        task_rows: [2, 2],
        stage: eliminated,
        velocity_limits: true,
    }
}

/// [`np10`] with `NG` general rows (0, or `velocity10::NG` with velocity limits).
type Mpc10<const NG: usize> = Mpc<
    f64,
    NQ,
    NA,
    NC,
    NX,
    NU,
    { np10::NV },
    { np10::NE },
    NT,
    { np10::K },
    { np10::NP },
    { np10::NZ },
    { np10::NEQ },
    NG,
    { np10::NH },
    NRH,
    { np10::NQL },
    { np10::NZP },
    { np10::NGR },
>;

/// A state near the nominal at sample `i`.
fn state(stages: &[np10::NominalStage<f64>], i: usize) -> np10::State<f64> {
    common::nominal_state(stages, i) + common::perturbation(0.5)
}

/// The condensed horizon QCQP at sample `index`, linearised at `point`.
type Condensed<const NG: usize> =
    HorizonQcqp<f64, { np10::NZ }, { np10::NEQ }, NG, { np10::NH }, NRH, { np10::NQL }>;

/// Builds the plan at `index` and condenses it at `point`: the condensed QCQP and its sparse
/// form.
fn forms<const NG: usize>(
    settings: MpcSettings<f64, { scorpio::NA }>,
    index: usize,
    point: &SVector<f64, 41>,
) -> (Box<Condensed<NG>>, SparseForm) {
    let scenario = Scenario::paper();
    let stages = nominal_stages(&scenario, scenario.horizon).unwrap();
    let table = scenario.nominal_table(&stages);
    let mut mpc: Box<Mpc10<NG>> = Box::new(Mpc::new(settings, scorpio::paper_tasks().unwrap()));
    mpc.build(&scenario.model, &table, index, &state(&stages, index))
        .unwrap();
    let mut ws: Box<
        CondenseWorkspace<
            f64,
            NX,
            { np10::NZ },
            NT,
            NC,
            { np10::NP },
            { np10::NEQ },
            NG,
            { np10::NV },
            { np10::NZP },
            { np10::NGR },
        >,
    > = Box::new(CondenseWorkspace::new());
    let mut qcqp: Box<Condensed<NG>> = Box::new(HorizonQcqp::zeros());
    let rows = mpc.task_rows().unwrap();
    condense(
        &settings.condense,
        &rows,
        mpc.horizon(),
        point,
        None,
        &mut ws,
        &mut qcqp,
    )
    .unwrap();
    let sparse = sparse_problem(&settings.condense, &rows, mpc.horizon(), &qcqp, point);
    assert_eq!(sparse.problem.n, 41 + 10 * 16);
    (qcqp, sparse)
}

/// Builds the plan at `index`, condenses it at `point`, solves both forms with Clarabel and
/// returns the largest difference in `z` (relative to `1 + ‖z‖∞`) and of the condensed cost.
fn compare<const NG: usize>(
    settings: MpcSettings<f64, { scorpio::NA }>,
    index: usize,
    point: &SVector<f64, 41>,
) -> Diff {
    let (qcqp, sparse) = forms::<NG>(settings, index, point);
    let sparse = sparse.problem;
    assert_eq!(sparse.quadratic.len(), qcqp.active_hierarchy);
    // One solver on both forms (hmpc), and Clarabel on the sparse form: each must reach the
    // condensed optimum's cost. The plan has flat directions (the input regularisation is
    // 1e-6), so `z` itself agrees only to ~1e-5 at these tolerances; a modelling error in
    // the sparse form shows as a cost difference orders of magnitude larger.
    let tight = Settings::<f64>::default();
    let dense = to_problem(&*qcqp).solve_hmpc(&tight).unwrap();
    let lifted = sparse.solve_hmpc(&tight).unwrap();
    let clarabel = solve_clarabel(&sparse, reference_settings(1e-8)).unwrap();
    assert_eq!(dense.status, Status::Solved, "condensed");
    assert_eq!(lifted.status, Status::Solved, "sparse");
    assert_eq!(clarabel.status, Status::Solved, "sparse, Clarabel");
    let scale = 1.0 + dense.x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let dz = (0..41).fold(0.0f64, |m, i| m.max((dense.x[i] - lifted.x[i]).abs())) / scale;
    let cost = |x: &[f64]| qcqp.cost(&SVector::<f64, 41>::from_column_slice(&x[..41]));
    let c_dense = cost(&dense.x);
    let rel = |c: f64| (c - c_dense).abs() / c_dense.abs().max(1e-12);
    Diff {
        objective: c_dense,
        z: dz,
        cost: rel(cost(&lifted.x)),
        clarabel_cost: rel(cost(&clarabel.x)),
    }
}

/// Differences between the forms (see [`compare`]).
struct Diff {
    /// The condensed optimum's cost.
    objective: f64,
    /// hmpc, sparse vs condensed: `‖Δz‖∞ / (1 + ‖z‖∞)`.
    z: f64,
    /// hmpc, relative difference of the condensed cost.
    cost: f64,
    /// Clarabel on the sparse form against hmpc on the condensed: relative cost difference.
    clarabel_cost: f64,
}

impl Diff {
    fn check(&self, what: &str) {
        assert!(self.z < 1e-4, "{what}: z differs by {:e}", self.z);
        assert!(self.cost < 1e-6, "{what}: cost differs by {:e}", self.cost);
        assert!(
            self.clarabel_cost < 1e-6,
            "{what}: Clarabel's cost differs by {:e}",
            self.clarabel_cost
        );
    }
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
            compare::<0>(scorpio::paper_settings(), index, &point).check(&format!("index {index}"));
        }
    }
}

#[test]
fn sparse_form_gives_the_condensed_plan_with_the_paper_cost_form() {
    let mut settings = scorpio::paper_settings::<f64, { scorpio::NA }>();
    settings.linearisation.cost_form = CostForm::Paper;
    compare::<0>(settings, 30, &nonzero_point()).check("paper cost form");
}

/// The condensed cost is the sparse form's cost through the dynamics, at every `z`, not only
/// at the optimum: lifting `z` to the states it implies (the sparse form's equality rows
/// solved for them), the two agree, constant included, to rounding. So it sees terms far below
/// the plans' tolerances: the force block's cross term under the paper's cost form (its weight
/// is 1e-6), which the condensed plan alone cannot tell apart, or the cost's constant, which
/// no plan depends on. Both cost forms, with the paper's identity task weights and with the
/// full task-inertia weight (whose factor the condenser applies to the cost rows; an identity
/// one it skips), and with the velocity-increment weight (which the sparse form writes through
/// the states).
#[test]
fn the_condensed_cost_is_the_sparse_cost_through_the_dynamics() {
    let paper = scorpio::paper_settings::<f64, { scorpio::NA }>;
    let inertia = TaskWeight::TaskInertia {
        regularisation: 1.0,
    };
    let mut variants = Vec::new();
    for form in [CostForm::Exact, CostForm::Paper] {
        for weight in [paper().linearisation.weight, inertia] {
            let mut settings = paper();
            settings.linearisation.cost_form = form;
            settings.linearisation.weight = weight;
            variants.push((format!("{form:?}, {weight:?}"), settings));
        }
    }
    let mut settings = paper();
    settings.condense.velocity_increment_weight = 10.0;
    variants.push(("velocity increment weight".into(), settings));
    for (what, settings) in variants {
        let (qcqp, sparse) = forms::<0>(settings, 30, &nonzero_point());
        let lift = lifting(&sparse.problem);
        for k in 0..5 {
            let z = SVector::<f64, 41>::from_fn(|i, _| {
                0.1 * ((i * (k + 2)) as f64 * 0.37 + k as f64).sin()
            });
            let condensed = qcqp.cost(&z);
            let lifted = sparse.problem.objective(&lift(&z)) + sparse.cost_constant;
            let difference = condensed - lifted;
            assert!(
                difference.abs() <= 1e-11 * (1.0 + condensed.abs()),
                "{what}: condensed {condensed:e}, difference {difference:e}"
            );
        }
    }
}

/// `z ↦ [z; δx_1 … δx_NP]`: the states the sparse form's equality rows (its dynamics) give
/// for the plan `z` (`A = [A_z, A_x]`, `A_x` square: `δx = A_x⁻¹ (b − A_z z)`).
fn lifting(sparse: &QcqpProblem) -> impl Fn(&SVector<f64, 41>) -> Vec<f64> + '_ {
    let (n, nz, rows) = (sparse.n, 41, sparse.b.len());
    assert_eq!(rows, n - nz, "one equality row per lifted state");
    let a = DMatrix::from_row_slice(rows, n, &sparse.a);
    let b = DVector::from_column_slice(&sparse.b);
    let a_x = a.columns(nz, n - nz).into_owned().lu();
    move |z| {
        let x = a_x.solve(&(&b - a.columns(0, nz) * z)).unwrap();
        let w = DVector::from_iterator(n, z.iter().chain(x.iter()).copied());
        let residual = (&a * &w - &b).amax();
        assert!(residual < 1e-9, "the dynamics off by {residual:e}");
        w.as_slice().to_vec()
    }
}

#[test]
fn sparse_form_gives_the_condensed_plan_with_the_task_inertia_weight() {
    // The task inertia is a full matrix: its Cholesky factor is not diagonal, which takes the
    // condenser's general path of `Lᵀ` times the cost rows (the paper's weights are diagonal).
    let mut settings = scorpio::paper_settings::<f64, { scorpio::NA }>();
    settings.linearisation.weight = TaskWeight::TaskInertia {
        regularisation: 1.0,
    };
    compare::<0>(settings, 0, &SVector::zeros()).check("task inertia weight");
}

#[test]
fn sparse_form_gives_the_condensed_plan_with_velocity_limits() {
    let mut settings = scorpio::paper_settings::<f64, { scorpio::NA }>();
    // Tight enough to be active somewhere along the horizon at mid-run.
    settings.condense.velocity_limit = Some(0.3);
    compare::<{ velocity10::NG }>(settings, 30, &SVector::zeros()).check("velocity limits");
}

#[test]
fn sparse_form_gives_the_condensed_plan_with_a_velocity_increment_weight() {
    // The condenser adds w ‖B^v δv_i‖² on the inputs; the sparse form writes it through the
    // states and the dynamics. A weight large enough to move the plan.
    let mut settings = scorpio::paper_settings::<f64, { scorpio::NA }>();
    settings.condense.velocity_increment_weight = 10.0;
    for index in [0, 30, 60] {
        compare::<0>(settings, index, &nonzero_point()).check(&format!("index {index}"));
    }
    let plain = compare::<0>(scorpio::paper_settings(), 30, &nonzero_point());
    let priced = compare::<0>(settings, 30, &nonzero_point());
    assert!(
        (plain.objective - priced.objective).abs() > 1e-3 * plain.objective.abs().max(1.0),
        "the weight did not change the plan's cost: {} vs {}",
        plain.objective,
        priced.objective
    );
}

#[test]
fn clarabel_sparse_re_plan_matches_the_hmpc_re_plan() {
    use hmpc::mpc_sparse::plan_clarabel_sparse;
    use hmpc_core::mpc::scorpio::{ScorpioMpc10, ScorpioSolver10};
    let scenario = Scenario::paper();
    let stages = nominal_stages(&scenario, scenario.horizon).unwrap();
    let table = scenario.nominal_table(&stages);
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
    assert!(dz < 1e-4, "z differs by {dz:e}");
}

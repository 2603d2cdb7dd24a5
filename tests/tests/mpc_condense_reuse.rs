//! A re-plan condenses only the stages it has not seen (the rest of the condensed matrices
//! are the previous plan's, moved by the shift). That must give exactly the QCQP that
//! condensing every stage gives: checked bit for bit over a receding run with re-plans that
//! shift by `N_e`, by 0 (the same sample again), by more than the horizon (nothing kept),
//! for the paper's settings, the paper's cost form, velocity limits and the force-variable
//! form in f64, and the paper's settings in f32.

use hmpc_core::linearise::CostForm;
use hmpc_core::mpc::condense::{condense, CondenseWorkspace, HorizonQcqp};
use hmpc_core::mpc::controller::{Mpc, MpcError, MpcSettings, NominalPoint, NominalSource};
use hmpc_core::mpc::layout::{packed_triangle, state_rows_len};
use hmpc_core::mpc::scorpio::{self, NA, NC, NQ, NRH, NT, NU, NX};
use hmpc_core::mpc::solver::IpmSolver;
use hmpc_core::qcqp::workspace_len;
use hmpc_core::real::Real;
use std::cell::Cell;

use crate::common::PaperNominal;

/// Re-plan samples: shifts 3, 3, 0, 3, 31 (past the horizon), 3, 1.
const INDICES: [usize; 8] = [0, 3, 6, 6, 9, 40, 43, 44];

macro_rules! check_receding {
    ($settings:expr, $mpc:ty, $solver:ty, $nz:literal, $neq:literal, $ng:literal) => {
        check_receding!(f64, $settings, $mpc, $solver, $nz, $neq, $ng)
    };
    ($t:ty, $settings:expr, $mpc:ty, $solver:ty, $nz:literal, $neq:literal, $ng:literal) => {{
        let settings: MpcSettings<$t, { scorpio::NA }> = $settings;
        let nominal = PaperNominal::<$t>::new(80);
        let table = nominal.table();
        let mut mpc: Box<$mpc> = Box::new(Mpc::new(settings, nominal.tasks.clone()));
        let mut solver = Box::new(<$solver>::new(scorpio::solver_settings()));
        // NX 16, NT 4, NC 4, NP 10; NV from NZ = 10 NV + 1.
        let mut ws: Box<
            CondenseWorkspace<
                $t,
                16,
                $nz,
                4,
                4,
                10,
                $neq,
                $ng,
                { ($nz - 1) / 10 },
                { packed_triangle($nz) },
                { state_rows_len(4, ($nz - 1) / 10, 10) },
            >,
        > = Box::new(CondenseWorkspace::new());
        let mut fresh: Box<HorizonQcqp<$t, $nz, $neq, $ng, 9, NRH, 18>> =
            Box::new(HorizonQcqp::zeros());
        for (k, &index) in INDICES.iter().enumerate() {
            let x = nominal.perturbed_state(index);
            mpc.plan(&scorpio::MODEL, &table, solver.as_mut(), index, &x)
                .unwrap();
            // Every stage condensed again, at the same linearisation point.
            condense(
                &settings.condense,
                &mpc.task_rows().unwrap(),
                mpc.horizon(),
                mpc.linearisation_point(),
                None,
                &mut ws,
                &mut fresh,
            )
            .unwrap();
            assert!(k == 0 || mpc.linearisation_point().amax() > nalgebra::convert(0.0));
            assert!(mpc.qcqp.active_hierarchy > 0);
            assert_eq!(
                mpc.qcqp.p, fresh.p,
                "P at sample {index} (plan {k}) differs from a full condense"
            );
            assert!(mpc.qcqp == *fresh, "QCQP at sample {index} (plan {k})");
        }
    }};
}

#[test]
fn receding_condense_equals_a_full_one_bit_for_bit() {
    check_receding!(
        scorpio::paper_settings(),
        scorpio::ScorpioMpc10<f64>,
        scorpio::ScorpioSolver10<f64>,
        41,
        0,
        0
    );
}

#[test]
fn receding_condense_equals_a_full_one_with_the_paper_cost_form() {
    let mut settings = scorpio::paper_settings::<f64, { scorpio::NA }>();
    settings.linearisation.cost_form = CostForm::Paper;
    check_receding!(
        settings,
        scorpio::ScorpioMpc10<f64>,
        scorpio::ScorpioSolver10<f64>,
        41,
        0,
        0
    );
}

/// `N_p = 10` with velocity limits (`NG = 2·NQ·N_p`).
type Mpc10Limited =
    Mpc<f64, NQ, NA, NC, NX, NU, NA, 0, NT, 2, 10, 41, 0, 160, 9, NRH, 18, 861, 880>;
type Solver10Limited = IpmSolver<f64, { workspace_len(41, 0, 160, 9, NRH) }>;

#[test]
fn receding_condense_equals_a_full_one_with_velocity_limits() {
    let mut settings = scorpio::paper_settings::<f64, { scorpio::NA }>();
    settings.condense.velocity_limit = Some(0.3);
    check_receding!(settings, Mpc10Limited, Solver10Limited, 41, 0, 160);
}

#[test]
fn receding_condense_equals_a_full_one_with_force_variables() {
    check_receding!(
        scorpio::paper_settings(),
        scorpio::ScorpioForceMpc10<f64>,
        scorpio::ScorpioForceSolver10<f64>,
        81,
        40,
        0
    );
}

#[test]
fn receding_condense_equals_a_full_one_in_f32() {
    check_receding!(
        f32,
        scorpio::paper_settings(),
        scorpio::ScorpioMpc10<f32>,
        scorpio::ScorpioSolver10<f32>,
        41,
        0,
        0
    );
}

/// A plan whose condense fails (here: velocity limits switched off while the QCQP has rows
/// for them) leaves no cache behind: the next re-plan, shifted from the failed one, condenses
/// every stage rather than moving the matrices of the plan before it.
#[test]
fn a_failed_condense_leaves_no_stale_cache() {
    let nominal = PaperNominal::<f64>::new(80);
    let table = nominal.table();
    let mut settings = scorpio::paper_settings::<f64, { scorpio::NA }>();
    settings.condense.velocity_limit = Some(0.3);
    let mut mpc: Box<Mpc10Limited> = Box::new(Mpc::new(settings, nominal.tasks.clone()));
    let mut solver = Box::new(Solver10Limited::new(scorpio::solver_settings()));
    for (index, limit, ok) in [(0, Some(0.3), true), (3, None, false), (6, Some(0.3), true)] {
        mpc.settings.condense.velocity_limit = limit;
        let x = nominal.perturbed_state(index);
        let planned = mpc.plan(&scorpio::MODEL, &table, solver.as_mut(), index, &x);
        assert_eq!(planned.is_ok(), ok, "plan at sample {index}");
    }
    let mut ws: Box<CondenseWorkspace<f64, 16, 41, 4, 4, 10, 0, 160, 4, 861, 880>> =
        Box::new(CondenseWorkspace::new());
    let mut fresh: Box<HorizonQcqp<f64, 41, 0, 160, 9, NRH, 18>> = Box::new(HorizonQcqp::zeros());
    condense(
        &settings.condense,
        &mpc.task_rows().unwrap(),
        mpc.horizon(),
        mpc.linearisation_point(),
        None,
        &mut ws,
        &mut fresh,
    )
    .unwrap();
    assert!(
        mpc.qcqp == *fresh,
        "the plan after the failed one differs from a full condense"
    );
}

/// `Some(s)` is checked against what the workspace can know: a fresh workspace, a shift of
/// the whole horizon or more, and a ring that did not move by `s` all condense every stage.
#[test]
fn a_shift_the_cache_cannot_serve_condenses_everything() {
    let nominal = PaperNominal::<f64>::new(80);
    let table = nominal.table();
    let settings = scorpio::paper_settings::<f64, { scorpio::NA }>();
    let mut mpc: Box<scorpio::ScorpioMpc10<f64>> =
        Box::new(Mpc::new(settings, nominal.tasks.clone()));
    let mut solver = Box::new(scorpio::ScorpioSolver10::<f64>::new(
        scorpio::solver_settings(),
    ));
    let index = 7;
    mpc.plan(
        &scorpio::MODEL,
        &table,
        solver.as_mut(),
        index,
        &nominal.perturbed_state(index),
    )
    .unwrap();
    let condense_with =
        |shifted, ws: &mut CondenseWorkspace<f64, 16, 41, 4, 4, 10, 0, 0, 4, 861, 880>| {
            let mut out: Box<HorizonQcqp<f64, 41, 0, 0, 9, NRH, 18>> =
                Box::new(HorizonQcqp::zeros());
            condense(
                &settings.condense,
                &mpc.task_rows().unwrap(),
                mpc.horizon(),
                mpc.linearisation_point(),
                shifted,
                ws,
                &mut out,
            )
            .unwrap();
            out
        };
    let mut ws = Box::new(CondenseWorkspace::new());
    let full = condense_with(None, &mut ws);
    assert!(*full == mpc.qcqp);
    // A workspace that has never condensed.
    assert!(*condense_with(Some(3), &mut Box::new(CondenseWorkspace::new())) == *full);
    // The ring has not moved since `full`: a claimed shift of 3 or of NP is not taken.
    assert!(*condense_with(Some(3), &mut ws.clone()) == *full);
    assert!(*condense_with(Some(10), &mut ws.clone()) == *full);
    // Shift 0 (the same horizon again) is taken, and changes nothing.
    assert!(*condense_with(Some(0), &mut ws) == *full);
}

/// A nominal source that counts the samples read from it.
struct CountingSource<'a, S> {
    inner: &'a S,
    reads: Cell<usize>,
}

impl<S: NominalSource<f64, NX, NU, NT>> NominalSource<f64, NX, NU, NT> for CountingSource<'_, S> {
    fn point(&self, index: usize, out: &mut NominalPoint<f64, NX, NU, NT>) -> bool {
        self.reads.set(self.reads.get() + 1);
        self.inner.point(index, out)
    }
}

/// `Mpc::prepare` (the preparation phase before a plan's state is known) linearises and
/// condenses the matrices once: the plan at that sample then reads only its initial nominal
/// sample (no stage is linearised again) and is the unprepared plan bit for bit, at the first
/// plan and at a re-plan prepared ahead; a receding run afterwards stays identical too.
#[test]
fn a_prepared_plan_is_the_unprepared_one_and_linearises_nothing_again() {
    let nominal = PaperNominal::<f64>::new(80);
    let table = nominal.table();
    let source = CountingSource {
        inner: &table,
        reads: Cell::new(0),
    };
    let settings = scorpio::paper_settings::<f64, { scorpio::NA }>();
    let new_mpc = || -> Box<scorpio::ScorpioMpc10<f64>> {
        Box::new(Mpc::new(settings, nominal.tasks.clone()))
    };
    let (mut prepared, mut plain) = (new_mpc(), new_mpc());
    let new_solver = || {
        Box::new(scorpio::ScorpioSolver10::<f64>::new(
            scorpio::solver_settings(),
        ))
    };
    let (mut solver_a, mut solver_b) = (new_solver(), new_solver());
    // Prepared before the first plan, and ahead of both re-plans at sample 6.
    let prepare_at = [0, 6];
    for (k, &index) in INDICES.iter().enumerate() {
        if prepare_at.contains(&index) {
            prepared.prepare(&scorpio::MODEL, &source, index).unwrap();
            // The window's N_p + 1 samples (stages and terminal) at the first; at a shift
            // of 3, the 3 new stages' and the terminal's; none for the same window again.
            let expected = match (index, INDICES[k.saturating_sub(1)]) {
                (0, _) => 11,
                (6, 6) => 0,
                _ => 4,
            };
            assert_eq!(source.reads.get(), expected, "prepare at sample {index}");
            // And condenses the matrices of those stages (the terminal's are the last one's).
            let condensed = match expected {
                11 => 10,
                4 => 3,
                _ => 0,
            };
            assert_eq!(prepared.condensed_stages(), condensed, "prepare at {index}");
        }
        source.reads.set(0);
        let x = nominal.perturbed_state(index);
        prepared
            .plan(&scorpio::MODEL, &source, solver_a.as_mut(), index, &x)
            .unwrap();
        if prepare_at.contains(&index) {
            assert_eq!(
                source.reads.get(),
                1,
                "the prepared plan at sample {index} reads its initial sample only"
            );
            assert_eq!(
                prepared.condensed_stages(),
                0,
                "the prepared plan at sample {index} condenses no stage again"
            );
        }
        source.reads.set(0);
        plain
            .plan(&scorpio::MODEL, &table, solver_b.as_mut(), index, &x)
            .unwrap();
        // Unprepared: the new stages of each shift (3, 0 for the same sample, all after a
        // jump past the horizon or at the first plan).
        let shift = index - INDICES[k.saturating_sub(1)];
        let expected = if k == 0 || shift >= 10 { 10 } else { shift };
        assert_eq!(plain.condensed_stages(), expected, "plain plan at {index}");
        assert!(prepared.qcqp == plain.qcqp, "QCQP at sample {index}");
        assert_eq!(
            prepared.solution, plain.solution,
            "solution at sample {index}"
        );
        assert_eq!(
            prepared.torque_plan(),
            plain.torque_plan(),
            "torque plan at sample {index}"
        );
    }
}

/// Preparing drops the plan in force (its stages are the ones prepared over): the controller
/// re-plans at its next step instead of reading torques of a horizon that moved.
#[test]
fn prepare_drops_the_plan_in_force() {
    let nominal = PaperNominal::<f64>::new(80);
    let table = nominal.table();
    let mut mpc: Box<scorpio::ScorpioMpc10<f64>> =
        Box::new(Mpc::new(scorpio::paper_settings(), nominal.tasks.clone()));
    let mut solver = Box::new(scorpio::ScorpioSolver10::<f64>::new(
        scorpio::solver_settings(),
    ));
    let x0 = nominal.perturbed_state(0);
    let first = mpc
        .step(&scorpio::MODEL, &table, solver.as_mut(), 0, &x0)
        .unwrap();
    assert!(first.solve.is_some());
    assert!(mpc.torque_plan().is_solved());
    mpc.prepare(&scorpio::MODEL, &table, 3).unwrap();
    assert!(!mpc.torque_plan().is_solved());
    let x1 = nominal.perturbed_state(1);
    let next = mpc
        .step(&scorpio::MODEL, &table, solver.as_mut(), 1, &x1)
        .unwrap();
    assert!(next.solve.is_some(), "the step after a prepare re-plans");
}

/// The solver with its workspace on the stack (`StackIpmSolver`, what the firmware links to
/// save the workspace's static RAM) solves every plan of a receding run exactly as the one
/// that owns its workspace, in f64 and f32, by the interior point as well as the active set.
#[test]
fn the_stack_workspace_solver_is_the_owned_one_bit_for_bit() {
    fn run<T: Real>(interior_point_only: bool) {
        let nominal = PaperNominal::<T>::new(80);
        let table = nominal.table();
        let settings = scorpio::paper_settings::<T, { scorpio::NA }>();
        let solver_settings = scorpio::solver_settings::<T>().with_active_set(!interior_point_only);
        let new_mpc = || -> Box<scorpio::ScorpioMpc10<T>> {
            Box::new(Mpc::new(settings, nominal.tasks.clone()))
        };
        let (mut a, mut b) = (new_mpc(), new_mpc());
        let mut owned = Box::new(scorpio::ScorpioSolver10::<T>::new(solver_settings));
        let mut stack = scorpio::np10::StackSolver::<T>::new(solver_settings);
        let mut iterations = 0;
        for &index in &INDICES {
            let x = nominal.perturbed_state(index);
            let sa = a
                .plan(&scorpio::MODEL, &table, owned.as_mut(), index, &x)
                .unwrap();
            let sb = b
                .plan(&scorpio::MODEL, &table, &mut stack, index, &x)
                .unwrap();
            assert_eq!(sa, sb, "summary at sample {index}");
            assert_eq!(a.solution, b.solution, "solution at sample {index}");
            iterations += sa.iterations;
        }
        // With the active set off, the interior point's path was the one compared.
        assert!(iterations > 0 || !interior_point_only);
    }
    run::<f64>(false);
    run::<f64>(true);
    run::<f32>(false);
    run::<f32>(true);
}

/// A preparation that fails part-way (the nominal runs out inside its window) is an error by
/// name and leaves nothing behind, as a failed build does: the next plan starts cold and
/// linearises every stage, the same plan as after a reset.
#[test]
fn a_failed_preparation_leaves_nothing_behind() {
    let nominal = PaperNominal::<f64>::new(40);
    let table = nominal.table();
    let new_mpc = || -> Box<scorpio::ScorpioMpc10<f64>> {
        Box::new(Mpc::new(scorpio::paper_settings(), nominal.tasks.clone()))
    };
    let mut solver = Box::new(scorpio::ScorpioSolver10::<f64>::new(
        scorpio::solver_settings(),
    ));
    let (x0, x3) = (nominal.perturbed_state(0), nominal.perturbed_state(3));
    let (mut failed, mut reset) = (new_mpc(), new_mpc());
    for mpc in [&mut failed, &mut reset] {
        mpc.plan(&scorpio::MODEL, &table, solver.as_mut(), 0, &x0)
            .unwrap();
    }
    // Samples 35 ..= 45 are needed; the table ends at 39.
    assert!(matches!(
        failed.prepare(&scorpio::MODEL, &table, 35),
        Err(MpcError::Nominal { index: 40 })
    ));
    reset.reset();
    for mpc in [&mut failed, &mut reset] {
        mpc.plan(&scorpio::MODEL, &table, solver.as_mut(), 3, &x3)
            .unwrap();
        assert_eq!(mpc.condensed_stages(), 10);
    }
    assert_eq!(failed.linearisation_point(), reset.linearisation_point());
    assert!(failed.linearisation_point().iter().all(|v| *v == 0.0));
    assert_eq!(failed.solution, reset.solution);
    assert!(failed.qcqp == reset.qcqp);
}

/// Condensing checks the const sizes it is given, each on its own: `NZ = NP·NV + 1`,
/// `NEQ = NP·NE`, `NX = 2·NQ` (a caller of the free functions is not held to them by `Mpc`).
#[test]
fn condensing_refuses_each_inconsistent_size() {
    use hmpc_core::mpc::condense::{prepare_condense, CondenseError, Horizon};
    let settings = scorpio::paper_settings::<f64, { scorpio::NA }>().condense;
    // The paper's sizes: NQ 8, NX 16, NV 4, NE 0, NT 4, NC 4, NP 10, NZ 41, NEQ 0, NG 0, and the
    // packed caches' NZ (NZ + 1) / 2 = 861 and NT NV NP (NP + 1) / 2 = 880 (820 for NZ 40).
    let good = Horizon::<f64, 8, 16, 4, 0, 4, 4, 10>::zeros();
    let mut ws = CondenseWorkspace::<f64, 16, 41, 4, 4, 10, 0, 0, 4, 861, 880>::new();
    assert!(prepare_condense(&settings, &good, None, &mut ws).is_ok());
    let mut ws = CondenseWorkspace::<f64, 16, 40, 4, 4, 10, 0, 0, 4, 820, 880>::new();
    assert_eq!(
        prepare_condense(&settings, &good, None, &mut ws),
        Err(CondenseError::Dimensions),
        "NZ"
    );
    let mut ws = CondenseWorkspace::<f64, 16, 41, 4, 4, 10, 3, 0, 4, 861, 880>::new();
    assert_eq!(
        prepare_condense(&settings, &good, None, &mut ws),
        Err(CondenseError::Dimensions),
        "NEQ"
    );
    let odd = Horizon::<f64, 7, 16, 4, 0, 4, 4, 10>::zeros();
    let mut ws = CondenseWorkspace::<f64, 16, 41, 4, 4, 10, 0, 0, 4, 861, 880>::new();
    assert_eq!(
        prepare_condense(&settings, &odd, None, &mut ws),
        Err(CondenseError::Dimensions),
        "NX"
    );
}

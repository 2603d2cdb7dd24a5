//! The two forms of a horizon stage (`hmpc_core::mpc::stage`) are one problem: with the force
//! variables kept and the loop closure as equalities, or with `δF_c` eliminated through the
//! closure. Checked on a random linearisation against the closure solved here (dense LU) for
//! `δF_c`: at any `(δx, δΓ)` both forms give the same next state, task residual and force
//! residual, and the force-variables form satisfies its equalities. The closure's value `h` is
//! random here too: the terms it brings in (`k = (−H_F)⁻¹ h` in the eliminated dynamics, task
//! and force) changed sign unnoticed by the rest of the suite.

use hmpc::qcqp::random::Rng;
use hmpc_core::linearise::StageLinearisation;
use hmpc_core::mpc::stage::{Stage, StageError};
use nalgebra::{SMatrix, SVector};

const NQ: usize = 2;
const NX: usize = 4;
const NA: usize = 2;
const NC: usize = 2;
const NU: usize = NA + NC;
const NT: usize = 3;

type Linearisation = StageLinearisation<f64, NQ, NX, NU, NC, NT>;

fn random<const R: usize, const C: usize>(rng: &mut Rng) -> SMatrix<f64, R, C> {
    SMatrix::from_fn(|_, _| rng.range(-1.0, 1.0))
}

/// Random dynamics (explicit Euler's position rows `[I, Δt I]` and zeros, what the
/// linearisation writes and a stage assumes; random velocity rows), closure and task rows;
/// `∂h/∂F_c` symmetric negative definite (it is `−J_c M⁻¹ J_cᵀ`), the task weight symmetric
/// positive definite.
fn linearisation(rng: &mut Rng) -> Linearisation {
    let mut lin = Linearisation::zeros();
    lin.a = random(rng);
    lin.b = random(rng);
    let dt = rng.range(0.001, 0.1);
    for r in 0..NQ {
        for c in 0..NX {
            lin.a[(r, c)] = if c == r {
                1.0
            } else if c == NQ + r {
                dt
            } else {
                0.0
            };
        }
        for c in 0..NU {
            lin.b[(r, c)] = 0.0;
        }
    }
    lin.defect = random(rng);
    lin.closure.value = random(rng);
    lin.closure.dx = random(rng);
    lin.closure.du = random(rng);
    let r: SMatrix<f64, NC, NC> = random(rng);
    let h_f = -(r * r.transpose() + SMatrix::<f64, NC, NC>::identity());
    lin.closure.du.fixed_columns_mut::<NC>(NA).copy_from(&h_f);
    lin.task_error.value = random(rng);
    lin.task_error.dx = random(rng);
    lin.task_error.du = random(rng);
    let w: SMatrix<f64, NT, NT> = random(rng);
    lin.weight = w * w.transpose() + SMatrix::<f64, NT, NT>::identity();
    lin
}

fn close<const R: usize>(a: &SVector<f64, R>, b: &SVector<f64, R>) -> bool {
    (a - b).amax() <= 1e-12 * (1.0 + b.amax())
}

#[test]
fn eliminating_the_force_variables_is_the_same_stage() {
    let mut rng = Rng::new(7);
    let (force_weight, force_nominal) = (0.3, SVector::<f64, NC>::new(1.5, -0.5));
    for case in 0..5 {
        let lin = linearisation(&mut rng);
        let mut kept = Stage::<f64, NQ, NX, NU, NC, NT, NC>::zeros();
        kept.with_force_variables::<NA>(&lin, &force_nominal, force_weight, false)
            .unwrap();
        let mut eliminated = Stage::<f64, NQ, NX, NA, 0, NT, NC>::zeros();
        eliminated
            .with_force_eliminated::<NU>(&lin, &force_nominal, force_weight, false)
            .unwrap();
        assert_eq!(kept.force.weight_factor, eliminated.force.weight_factor);
        assert_eq!(
            kept.force.weight_factor,
            SMatrix::<f64, NC, NC>::identity() * force_weight.sqrt()
        );
        assert_eq!(kept.task.weight_factor, eliminated.task.weight_factor);
        for _ in 0..3 {
            let dx: SVector<f64, NX> = random(&mut rng);
            let dg: SVector<f64, NA> = random(&mut rng);
            // h + H_x δx + H_Γ δΓ + H_F δF = 0 for δF.
            let h_f = lin.closure.du.fixed_columns::<NC>(NA).into_owned();
            let rest = lin.closure.value
                + lin.closure.dx * dx
                + lin.closure.du.fixed_columns::<NA>(0) * dg;
            let df = h_f.lu().solve(&(-rest)).unwrap();
            let mut dv = SVector::<f64, NU>::zeros();
            dv.fixed_rows_mut::<NA>(0).copy_from(&dg);
            dv.fixed_rows_mut::<NC>(NA).copy_from(&df);

            let equalities = kept.eq_dx * dx + kept.eq_dv * dv + kept.eq_value;
            assert!(
                equalities.amax() < 1e-12,
                "case {case}: closure {equalities}"
            );
            let next = |a: &SMatrix<f64, NX, NX>, b: &SMatrix<f64, NX, NU>| a * dx + b * dv;
            assert_eq!(
                next(&lin.a, &lin.b) + lin.defect,
                kept.a() * dx + kept.b() * dv + kept.d
            );
            assert!(
                close(
                    &kept.next_state(&dx, dv.as_slice()),
                    &(kept.a() * dx + kept.b() * dv + kept.d)
                ),
                "case {case}: next_state"
            );
            let next_eliminated = eliminated.a() * dx + eliminated.b() * dg + eliminated.d;
            assert!(
                close(&next_eliminated, &(kept.a() * dx + kept.b() * dv + kept.d)),
                "case {case}: next state"
            );
            assert!(
                close(&eliminated.next_state(&dx, dg.as_slice()), &next_eliminated),
                "case {case}: eliminated next_state"
            );
            let task_kept = kept.task.dx * dx + kept.task.dv * dv + kept.task.value;
            let task_eliminated =
                eliminated.task.dx * dx + eliminated.task.dv * dg + eliminated.task.value;
            assert!(close(&task_eliminated, &task_kept), "case {case}: task");
            // The force residual is the absolute force F^d_c + δF_c in both forms.
            let force_kept = kept.force.dx * dx + kept.force.dv * dv + kept.force.value;
            let force_eliminated =
                eliminated.force.dx * dx + eliminated.force.dv * dg + eliminated.force.value;
            assert!(
                close(&force_kept, &(force_nominal + df)),
                "case {case}: force {force_kept} vs {}",
                force_nominal + df
            );
            assert!(
                close(&force_eliminated, &(force_nominal + df)),
                "case {case}"
            );
        }
    }
}

/// The paper's cost form (32) drops the task error's cross term: eliminating `δF_c` then
/// leaves the state derivative the PD part alone, not the closure's dependence on `δx`.
#[test]
fn the_paper_form_keeps_the_pd_state_derivative_when_eliminating() {
    let mut rng = Rng::new(11);
    let lin = linearisation(&mut rng);
    let mut eliminated = Stage::<f64, NQ, NX, NA, 0, NT, NC>::zeros();
    eliminated
        .with_force_eliminated::<NU>(&lin, &SVector::zeros(), 1.0, true)
        .unwrap();
    assert_eq!(eliminated.task.dx, lin.task_error.dx);
    assert!(eliminated.task.drop_cross_term);
}

/// Each form refuses dimensions it is not: the force-variables form needs `NV = NA + NC` and
/// `NE = NC`, the eliminated one `NU = NV + NC` and `NE = 0`, each condition on its own.
#[test]
fn a_stage_of_the_wrong_dimensions_is_refused() {
    let lin = linearisation(&mut Rng::new(3));
    let f = SVector::<f64, NC>::zeros();
    // NV = NA + NC but NE = 1 ≠ NC.
    let mut one_equality = Stage::<f64, NQ, NX, NU, 1, NT, NC>::zeros();
    assert_eq!(
        one_equality.with_force_variables::<NA>(&lin, &f, 1.0, false),
        Err(StageError::Dimensions)
    );
    // NE = NC but NV = 4 ≠ 1 + NC (a linearisation of four inputs read as one actuator).
    let mut right_equalities = Stage::<f64, NQ, NX, NU, NC, NT, NC>::zeros();
    assert_eq!(
        right_equalities.with_force_variables::<1>(&lin, &f, 1.0, false),
        Err(StageError::Dimensions)
    );
    // NU = NV + NC but NE = 1 ≠ 0.
    let mut with_equality = Stage::<f64, NQ, NX, NA, 1, NT, NC>::zeros();
    assert_eq!(
        with_equality.with_force_eliminated::<NU>(&lin, &f, 1.0, false),
        Err(StageError::Dimensions)
    );
    // NE = 0 but NV = NA + 1.
    let mut too_many = Stage::<f64, NQ, NX, { NA + 1 }, 0, NT, NC>::zeros();
    assert_eq!(
        too_many.with_force_eliminated::<NU>(&lin, &f, 1.0, false),
        Err(StageError::Dimensions)
    );
}

/// A stage keeps only the velocity rows of `A` and `B`: a linearisation whose position rows
/// are not explicit Euler's (`[I, Δt I]` in `A`, zeros in `B`) is refused by both forms, one
/// wrong entry at a time, rather than losing what differs.
#[test]
fn a_linearisation_that_is_not_explicit_euler_is_refused() {
    let f = SVector::<f64, NC>::zeros();
    let euler = linearisation(&mut Rng::new(5));
    let dt = euler.a[(0, NQ)];
    type Change = fn(&mut Linearisation);
    let cases: [(&str, Change); 4] = [
        ("A's identity", |l| l.a[(1, 1)] = 0.999),
        ("A's Δt", |l| l.a[(1, NQ + 1)] *= 2.0),
        ("A's zeros", |l| l.a[(0, NQ + 1)] = 1e-9),
        ("B's zeros", |l| l.b[(NQ - 1, 0)] = -1e-9),
    ];
    for (what, change) in cases {
        let mut lin = euler;
        change(&mut lin);
        let mut kept = Stage::<f64, NQ, NX, NU, NC, NT, NC>::zeros();
        assert_eq!(
            kept.with_force_variables::<NA>(&lin, &f, 1.0, false),
            Err(StageError::NotExplicitEuler),
            "{what}"
        );
        let mut eliminated = Stage::<f64, NQ, NX, NA, 0, NT, NC>::zeros();
        assert_eq!(
            eliminated.with_force_eliminated::<NU>(&lin, &f, 1.0, false),
            Err(StageError::NotExplicitEuler),
            "{what}"
        );
    }
    let mut stage = Stage::<f64, NQ, NX, NA, 0, NT, NC>::zeros();
    stage
        .with_force_eliminated::<NU>(&euler, &f, 1.0, false)
        .unwrap();
    assert_eq!(stage.dt, dt);
}

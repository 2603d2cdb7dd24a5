//! The linearisation of `hmpc_core::linearise` against central finite differences of the
//! nonlinear functions, evaluated independently (plain f64 model calls, nalgebra inverse).

use crate::common::fd;
use hmpc_core::linearise::{
    acceleration_derivatives, linearise_stage, linearise_terminal, AccelerationDerivatives,
    CostForm, LinearisationSettings, StackedReference, StageLinearisation, TaskRow, TaskWeight,
    TerminalLinearisation,
};
use hmpc_core::model::{FrameKinematics, RobotModel};
use hmpc_tests::planar::{six_bar, six_bar_closed, SixBar};
use nalgebra::{SMatrix, SVector};

const NQ: usize = 5;
const NA: usize = 3;
const NC: usize = 2;
const NX: usize = 10;
const NU: usize = 5;
const NT: usize = 3;

fn qdd(m: &SixBar, x: &SVector<f64, NX>, u: &SVector<f64, NU>) -> SVector<f64, NQ> {
    let q = x.fixed_rows::<NQ>(0).into_owned();
    let qd = x.fixed_rows::<NQ>(NQ).into_owned();
    let mut mass = SMatrix::<f64, NQ, NQ>::zeros();
    m.mass_matrix(&q, &mut mass);
    let mut b = SVector::<f64, NQ>::zeros();
    m.bias(&q, &qd, &mut b);
    let mut jc = SMatrix::<f64, NC, NQ>::zeros();
    m.constraint_jacobian(&q, &mut jc);
    let mut rhs = -b - jc.transpose() * u.fixed_rows::<NC>(NA);
    for (k, &j) in SixBar::ACTUATED.iter().enumerate() {
        rhs[j] += u[k];
    }
    mass.try_inverse().unwrap() * rhs
}

fn tasks() -> [TaskRow<f64>; NT] {
    [
        TaskRow {
            frame: 1,
            axis: 0,
            level: 0,
            kp: 40.0,
            kv: 2.0,
            weight: 1.0,
        },
        TaskRow {
            frame: 1,
            axis: 2,
            level: 0,
            kp: 40.0,
            kv: 2.0,
            weight: 1.0,
        },
        TaskRow {
            frame: 2,
            axis: 0,
            level: 1,
            kp: 30.0,
            kv: 3.0,
            weight: 1.0,
        },
    ]
}

fn settings(form: CostForm) -> LinearisationSettings<f64> {
    LinearisationSettings {
        dt: 0.01,
        baumgarte: 20.0,
        cost_form: form,
        weight: TaskWeight::TaskInertia {
            regularisation: 1e-6,
        },
    }
}

fn reference() -> StackedReference<f64, NT> {
    StackedReference {
        position: SVector::from([0.45, 0.2, 0.5]),
        velocity: SVector::from([0.1, -0.2, 0.05]),
        acceleration: SVector::from([0.3, 0.0, -0.1]),
    }
}

/// Task acceleration error `J q̈ + J̇ q̇ − ẍ^d(x)` evaluated without duals.
fn task_error(m: &SixBar, x: &SVector<f64, NX>, u: &SVector<f64, NU>) -> SVector<f64, NT> {
    let q = x.fixed_rows::<NQ>(0).into_owned();
    let qd = x.fixed_rows::<NQ>(NQ).into_owned();
    let a = qdd(m, x, u);
    let r = reference();
    let mut out = SVector::zeros();
    for (i, row) in tasks().iter().enumerate() {
        let mut kin = FrameKinematics::<f64, NQ>::zeros();
        m.frame_kinematics(row.frame, &q, &qd, &mut kin).unwrap();
        let jrow = kin.jacobian.row(row.axis);
        let acc = (jrow * a)[0] + kin.bias[row.axis];
        let vel = (jrow * qd)[0];
        let des = r.acceleration[i]
            + row.kp * (r.position[i] - kin.position[row.axis])
            + row.kv * (r.velocity[i] - vel);
        out[i] = acc - des;
    }
    out
}

fn closure(m: &SixBar, x: &SVector<f64, NX>, u: &SVector<f64, NU>, alpha: f64) -> SVector<f64, NC> {
    let q = x.fixed_rows::<NQ>(0).into_owned();
    let qd = x.fixed_rows::<NQ>(NQ).into_owned();
    let mut jc = SMatrix::<f64, NC, NQ>::zeros();
    m.constraint_jacobian(&q, &mut jc);
    let mut bias = SVector::<f64, NC>::zeros();
    m.constraint_bias(&q, &qd, &mut bias);
    let mut fc = SVector::<f64, NC>::zeros();
    m.loop_residual(&q, &mut fc);
    jc * qdd(m, x, u) + bias + 2.0 * alpha * jc * qd + alpha * alpha * fc
}

fn point() -> (SVector<f64, NX>, SVector<f64, NU>) {
    let q = six_bar_closed([0.9, -0.6, -0.9, -1.2, 0.4]);
    // A velocity not tangent to the loop, and a slightly open loop, to exercise every term.
    let mut x = SVector::<f64, NX>::zeros();
    for j in 0..NQ {
        x[j] = q[j] + 0.01 * (j as f64 - 2.0);
        x[NQ + j] = 0.3 * (j as f64) - 0.5;
    }
    (x, SVector::from([1.5, -2.0, 0.7, 3.0, -1.0]))
}

fn close<const R: usize, const C: usize>(a: &SMatrix<f64, R, C>, b: &SMatrix<f64, R, C>, tol: f64) {
    let err = (a - b).abs().max();
    let scale = 1.0 + b.abs().max();
    assert!(
        err <= tol * scale,
        "max error {err} (scale {scale})\n{a}\n{b}"
    );
}

#[test]
fn acceleration_derivatives_refuse_a_non_finite_state_or_input_by_name() {
    use hmpc_core::linearise::LinearisationError;
    use hmpc_core::model::ModelError;
    let m = six_bar();
    let mut d = AccelerationDerivatives::<f64, NQ, NX, NU>::zeros();
    for (bad_x, bad_u) in [
        (Some(3), None),
        (Some(NQ + 1), None),
        (None, Some(0)),
        (None, Some(NA)),
    ] {
        let mut x = SVector::<f64, NX>::repeat(0.1);
        let mut u = SVector::<f64, NU>::repeat(0.2);
        if let Some(i) = bad_x {
            x[i] = f64::NAN;
        }
        if let Some(i) = bad_u {
            u[i] = f64::INFINITY;
        }
        assert_eq!(
            acceleration_derivatives(&m, &x, &u, &mut d),
            Err(LinearisationError::Model(ModelError::NonFiniteInput)),
            "x[{bad_x:?}], u[{bad_u:?}]"
        );
    }
}

#[test]
fn acceleration_derivatives_match_finite_differences() {
    let m = six_bar();
    let (x, u) = point();
    let mut d = AccelerationDerivatives::<f64, NQ, NX, NU>::zeros();
    acceleration_derivatives::<_, f64, NQ, NA, NC, NX, NU>(&m, &x, &u, &mut d).unwrap();
    close(&d.qdd, &qdd(&m, &x, &u), 1e-12);
    close(&d.dqdd_dx, &fd(|x| qdd(&m, x, &u), &x), 1e-6);
    close(&d.dqdd_du, &fd(|u| qdd(&m, &x, u), &u), 1e-6);
}

#[test]
fn a_stage_with_one_non_finite_output_is_refused() {
    // Each input below reaches exactly one output of the stage (x^d_{i+1} only the defect,
    // the reference acceleration only the task error's value): the stage must still be
    // refused, not returned with that one part non-finite.
    use hmpc_core::linearise::LinearisationError;
    let m = six_bar();
    let (x, u) = point();
    let s = settings(CostForm::Exact);
    let mut lin = StageLinearisation::<f64, NQ, NX, NU, NC, NT>::zeros();
    let run = |x_next: &SVector<f64, NX>, r: &StackedReference<f64, NT>, lin: &mut _| {
        linearise_stage::<_, f64, NQ, NA, NC, NX, NU, NT>(&m, &tasks(), &s, &x, &u, x_next, r, lin)
    };
    assert_eq!(run(&(x * 1.001), &reference(), &mut lin), Ok(()));
    let mut x_next = x * 1.001;
    x_next[NQ + 1] = f64::NAN;
    assert_eq!(
        run(&x_next, &reference(), &mut lin),
        Err(LinearisationError::NonFinite)
    );
    assert!(lin.defect[NQ + 1].is_nan() && lin.a.iter().all(|v| v.is_finite()));
    let mut r = reference();
    r.acceleration[2] = f64::INFINITY;
    assert_eq!(
        run(&(x * 1.001), &r, &mut lin),
        Err(LinearisationError::NonFinite)
    );
    assert!(!lin.task_error.value[2].is_finite() && lin.defect.iter().all(|v| v.is_finite()));
}

#[test]
fn a_terminal_stage_with_one_non_finite_output_is_refused() {
    // The reference velocity reaches only the terminal PD error's value (not its derivative
    // or the weight).
    use hmpc_core::linearise::LinearisationError;
    let m = six_bar();
    let (x, _) = point();
    let s = settings(CostForm::Exact);
    let mut t = TerminalLinearisation::<f64, NQ, NX, NT>::zeros();
    let mut r = reference();
    r.velocity[1] = f64::NAN;
    assert_eq!(
        linearise_terminal::<_, f64, NQ, NA, NC, NX, NT>(&m, &tasks(), &s, &x, &r, &mut t),
        Err(LinearisationError::NonFinite)
    );
    assert!(t.value[1].is_nan() && t.dx.iter().all(|v| v.is_finite()));
    assert!(t.weight.iter().all(|v| v.is_finite()));
}

#[test]
fn stage_linearisation_matches_finite_differences() {
    let m = six_bar();
    let (x, u) = point();
    let s = settings(CostForm::Exact);
    let x_next = x * 1.001;
    let mut lin = StageLinearisation::<f64, NQ, NX, NU, NC, NT>::zeros();
    linearise_stage::<_, f64, NQ, NA, NC, NX, NU, NT>(
        &m,
        &tasks(),
        &s,
        &x,
        &u,
        &x_next,
        &reference(),
        &mut lin,
    )
    .unwrap();
    // Dynamics: A = I + Δt ∂f/∂x, defect = x + Δt f − x_next.
    let f = |x: &SVector<f64, NX>, u: &SVector<f64, NU>| {
        let mut out = SVector::<f64, NX>::zeros();
        let a = qdd(&m, x, u);
        for j in 0..NQ {
            out[j] = x[j] + 0.01 * x[NQ + j];
            out[NQ + j] = x[NQ + j] + 0.01 * a[j];
        }
        out
    };
    close(&lin.a, &fd(|x| f(x, &u), &x), 1e-7);
    close(&lin.b, &fd(|u| f(&x, u), &u), 1e-7);
    close(&lin.defect, &(f(&x, &u) - x_next), 1e-12);
    // Loop closure.
    close(&lin.closure.value, &closure(&m, &x, &u, 20.0), 1e-10);
    close(&lin.closure.dx, &fd(|x| closure(&m, x, &u, 20.0), &x), 1e-6);
    close(&lin.closure.du, &fd(|u| closure(&m, &x, u, 20.0), &u), 1e-6);
    // Task error.
    close(&lin.task_error.value, &task_error(&m, &x, &u), 1e-10);
    close(&lin.task_error.dx, &fd(|x| task_error(&m, x, &u), &x), 1e-6);
    close(&lin.task_error.du, &fd(|u| task_error(&m, &x, u), &u), 1e-6);
    // The weight is symmetric positive definite.
    close(&lin.weight, &lin.weight.transpose(), 1e-12);
    assert!(lin.weight.symmetric_eigenvalues().min() > 0.0);
}

#[test]
fn paper_form_keeps_only_the_pd_state_derivative() {
    let m = six_bar();
    let (x, u) = point();
    let mut lin = StageLinearisation::<f64, NQ, NX, NU, NC, NT>::zeros();
    linearise_stage::<_, f64, NQ, NA, NC, NX, NU, NT>(
        &m,
        &tasks(),
        &settings(CostForm::Paper),
        &x,
        &u,
        &x,
        &reference(),
        &mut lin,
    )
    .unwrap();
    // Same value and input derivative as the exact form; state derivative [K_p J, K_v J].
    close(&lin.task_error.value, &task_error(&m, &x, &u), 1e-10);
    close(&lin.task_error.du, &fd(|u| task_error(&m, &x, u), &u), 1e-6);
    let q = x.fixed_rows::<NQ>(0).into_owned();
    for (i, row) in tasks().iter().enumerate() {
        let mut kin = FrameKinematics::<f64, NQ>::zeros();
        m.frame_kinematics(row.frame, &q, &q, &mut kin).unwrap();
        for j in 0..NQ {
            let jj = kin.jacobian[(row.axis, j)];
            assert!((lin.task_error.dx[(i, j)] - row.kp * jj).abs() < 1e-12);
            assert!((lin.task_error.dx[(i, NQ + j)] - row.kv * jj).abs() < 1e-12);
        }
    }
}

#[test]
fn terminal_linearisation_matches_finite_differences() {
    let m = six_bar();
    let (x, _) = point();
    let s = settings(CostForm::Exact);
    let r = reference();
    let pd = |x: &SVector<f64, NX>| {
        let q = x.fixed_rows::<NQ>(0).into_owned();
        let qd = x.fixed_rows::<NQ>(NQ).into_owned();
        let mut out = SVector::<f64, NT>::zeros();
        for (i, row) in tasks().iter().enumerate() {
            let mut kin = FrameKinematics::<f64, NQ>::zeros();
            m.frame_kinematics(row.frame, &q, &qd, &mut kin).unwrap();
            let vel = (kin.jacobian.row(row.axis) * qd)[0];
            out[i] =
                row.kp * (r.position[i] - kin.position[row.axis]) + row.kv * (r.velocity[i] - vel);
        }
        out
    };
    let mut t = TerminalLinearisation::<f64, NQ, NX, NT>::zeros();
    linearise_terminal::<_, f64, NQ, NA, NC, NX, NT>(&m, &tasks(), &s, &x, &r, &mut t).unwrap();
    close(&t.value, &pd(&x), 1e-12);
    close(&t.dx, &fd(pd, &x), 1e-6);
}

#[test]
fn f32_linearisation_agrees_with_f64() {
    let m = six_bar();
    let (x, u) = point();
    let s64 = settings(CostForm::Exact);
    let rows32 = tasks().map(|t| TaskRow {
        frame: t.frame,
        axis: t.axis,
        level: t.level,
        kp: t.kp as f32,
        kv: t.kv as f32,
        weight: t.weight as f32,
    });
    let s32 = LinearisationSettings {
        dt: 0.01f32,
        baumgarte: 20.0f32,
        cost_form: CostForm::Exact,
        weight: TaskWeight::TaskInertia {
            regularisation: 1e-6f32,
        },
    };
    let r = reference();
    let r32 = StackedReference {
        position: r.position.cast::<f32>(),
        velocity: r.velocity.cast::<f32>(),
        acceleration: r.acceleration.cast::<f32>(),
    };
    let mut l64 = StageLinearisation::<f64, NQ, NX, NU, NC, NT>::zeros();
    let mut l32 = StageLinearisation::<f32, NQ, NX, NU, NC, NT>::zeros();
    linearise_stage::<_, f64, NQ, NA, NC, NX, NU, NT>(&m, &tasks(), &s64, &x, &u, &x, &r, &mut l64)
        .unwrap();
    linearise_stage::<_, f32, NQ, NA, NC, NX, NU, NT>(
        &m,
        &rows32,
        &s32,
        &x.cast::<f32>(),
        &u.cast::<f32>(),
        &x.cast::<f32>(),
        &r32,
        &mut l32,
    )
    .unwrap();
    close(&l32.a.cast::<f64>(), &l64.a, 1e-4);
    close(&l32.b.cast::<f64>(), &l64.b, 1e-4);
    close(&l32.closure.dx.cast::<f64>(), &l64.closure.dx, 1e-4);
    close(&l32.task_error.dx.cast::<f64>(), &l64.task_error.dx, 1e-4);
}

/// `Λ = (J M⁻¹ N_cᵀ Jᵀ + μ I)⁻¹` from plain model calls and nalgebra inverses.
fn task_inertia(m: &SixBar, q: &SVector<f64, NQ>, mu: f64) -> SMatrix<f64, NT, NT> {
    let mut mass = SMatrix::<f64, NQ, NQ>::zeros();
    m.mass_matrix(q, &mut mass);
    let minv = mass.try_inverse().unwrap();
    let mut jc = SMatrix::<f64, NC, NQ>::zeros();
    m.constraint_jacobian(q, &mut jc);
    let lambda_c = (jc * minv * jc.transpose()).try_inverse().unwrap();
    let projected = minv - minv * jc.transpose() * lambda_c * jc * minv;
    let mut j = SMatrix::<f64, NT, NQ>::zeros();
    for (i, row) in tasks().iter().enumerate() {
        let mut kin = FrameKinematics::<f64, NQ>::zeros();
        m.frame_kinematics(row.frame, q, q, &mut kin).unwrap();
        j.set_row(i, &kin.jacobian.row(row.axis));
    }
    (j * projected * j.transpose() + SMatrix::<f64, NT, NT>::identity() * mu)
        .try_inverse()
        .unwrap()
}

#[test]
fn task_inertia_weight_matches_direct_inverse_on_stage_and_terminal() {
    let m = six_bar();
    let (x, u) = point();
    let s = settings(CostForm::Exact);
    let q = x.fixed_rows::<NQ>(0).into_owned();
    let expected = task_inertia(&m, &q, 1e-6);
    let mut lin = StageLinearisation::<f64, NQ, NX, NU, NC, NT>::zeros();
    linearise_stage::<_, f64, NQ, NA, NC, NX, NU, NT>(
        &m,
        &tasks(),
        &s,
        &x,
        &u,
        &x,
        &reference(),
        &mut lin,
    )
    .unwrap();
    close(&lin.weight, &expected, 1e-9);
    let mut t = TerminalLinearisation::<f64, NQ, NX, NT>::zeros();
    linearise_terminal::<_, f64, NQ, NA, NC, NX, NT>(&m, &tasks(), &s, &x, &reference(), &mut t)
        .unwrap();
    close(&t.weight, &expected, 1e-9);
    // The per-task weight is the diagonal of the rows' task weights.
    let per_task = LinearisationSettings {
        weight: TaskWeight::PerTask,
        ..s
    };
    let weighted = tasks().map(|t| TaskRow {
        weight: if t.level == 0 { 2.0 } else { 0.5 },
        ..t
    });
    linearise_terminal::<_, f64, NQ, NA, NC, NX, NT>(
        &m,
        &weighted,
        &per_task,
        &x,
        &reference(),
        &mut t,
    )
    .unwrap();
    close(
        &t.weight,
        &SMatrix::<f64, NT, NT>::from_diagonal(&SVector::from([2.0, 2.0, 0.5])),
        0.0,
    );
}

//! Exact derivatives against central finite differences, on both Scorpio models, in `f64`
//! (tight) and `f32` (against the `f64` values):
//! `∂q̈/∂q`, `∂q̈/∂q̇` (with a nonzero constraint force), `J_c`, `J̇_c q̇`, every task Jacobian and `J̇ q̇`.

use hmpc_core::derivatives::{
    forward_dynamics, forward_dynamics_derivatives, DynamicsWorkspace, ForwardDynamicsDerivatives,
};
use hmpc_core::model::{FrameKinematics, RobotModel};
use hmpc_core::models::{Panda, Scorpio, ScorpioReduced};
use nalgebra::{SMatrix, SVector};

const H: f64 = 1e-6;

fn lcg(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

fn random<const N: usize>(seed: &mut u64, scale: f64) -> SVector<f64, N> {
    SVector::from_fn(|_, _| scale * lcg(seed))
}

/// Relative error `|a − b|∞ / (1 + |b|∞)`.
fn rel<const R: usize, const C: usize>(a: &SMatrix<f64, R, C>, b: &SMatrix<f64, R, C>) -> f64 {
    (a - b).amax() / (1.0 + b.amax())
}

fn qdd<M: RobotModel<N, A, C>, const N: usize, const A: usize, const C: usize>(
    m: &M,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    tau: &SVector<f64, N>,
    fc: &SVector<f64, C>,
) -> SVector<f64, N> {
    let mut ws = DynamicsWorkspace::new();
    forward_dynamics(m, q, qd, tau, fc, &mut ws).expect("forward dynamics");
    ws.qdd
}

struct Worst {
    dynamics: f64,
    constraint: f64,
    tasks: f64,
    f32_dynamics: f64,
}

fn check<M: RobotModel<N, A, C>, const N: usize, const A: usize, const C: usize>(
    m: &M,
    with_f32: bool,
) -> Worst {
    let mut seed = 11u64;
    let mut worst = Worst {
        dynamics: 0.0,
        constraint: 0.0,
        tasks: 0.0,
        f32_dynamics: f64::NAN,
    };
    if with_f32 {
        worst.f32_dynamics = 0.0;
    }
    for _ in 0..10 {
        let q = random::<N>(&mut seed, 1.5);
        let qd = random::<N>(&mut seed, 1.0);
        let tau = random::<N>(&mut seed, 5.0);
        let fc = random::<C>(&mut seed, 20.0);

        // Forward dynamics partials.
        let mut ws = DynamicsWorkspace::new();
        let mut out = ForwardDynamicsDerivatives::new();
        forward_dynamics_derivatives(m, &q, &qd, &tau, &fc, &mut ws, &mut out)
            .expect("derivatives");
        let mut fd_q = SMatrix::<f64, N, N>::zeros();
        let mut fd_qd = SMatrix::<f64, N, N>::zeros();
        for k in 0..N {
            let mut e = SVector::<f64, N>::zeros();
            e[k] = H;
            fd_q.set_column(
                k,
                &((qdd(m, &(q + e), &qd, &tau, &fc) - qdd(m, &(q - e), &qd, &tau, &fc))
                    / (2.0 * H)),
            );
            fd_qd.set_column(
                k,
                &((qdd(m, &q, &(qd + e), &tau, &fc) - qdd(m, &q, &(qd - e), &tau, &fc))
                    / (2.0 * H)),
            );
        }
        worst.dynamics = worst
            .dynamics
            .max(rel(&out.dqdd_dq, &fd_q))
            .max(rel(&out.dqdd_dqd, &fd_qd));

        // The same in f32, against the f64 values (one model: each scalar type instantiates
        // the generated code again, which costs compile time).
        if with_f32 {
            let mut ws32 = DynamicsWorkspace::<f32, N, C>::new();
            let mut out32 = ForwardDynamicsDerivatives::<f32, N>::new();
            forward_dynamics_derivatives(
                m,
                &q.cast::<f32>(),
                &qd.cast::<f32>(),
                &tau.cast::<f32>(),
                &fc.cast::<f32>(),
                &mut ws32,
                &mut out32,
            )
            .expect("f32 derivatives");
            worst.f32_dynamics = worst
                .f32_dynamics
                .max(rel(&out32.qdd.cast::<f64>(), &out.qdd))
                .max(rel(&out32.dqdd_dq.cast::<f64>(), &out.dqdd_dq))
                .max(rel(&out32.dqdd_dqd.cast::<f64>(), &out.dqdd_dqd));
        }

        // Constraint Jacobian and J̇_c q̇.
        let residual = |q: &SVector<f64, N>| {
            let mut r = SVector::<f64, C>::zeros();
            m.loop_residual(q, &mut r);
            r
        };
        let jacobian = |q: &SVector<f64, N>| {
            let mut j = SMatrix::<f64, C, N>::zeros();
            m.constraint_jacobian(q, &mut j);
            j
        };
        let mut fd_jc = SMatrix::<f64, C, N>::zeros();
        for k in 0..N {
            let mut e = SVector::<f64, N>::zeros();
            e[k] = H;
            fd_jc.set_column(k, &((residual(&(q + e)) - residual(&(q - e))) / (2.0 * H)));
        }
        let fd_jcdot_qd = (jacobian(&(q + qd * H)) - jacobian(&(q - qd * H))) / (2.0 * H) * qd;
        let mut jcdot_qd = SVector::<f64, C>::zeros();
        m.constraint_bias(&q, &qd, &mut jcdot_qd);
        worst.constraint = worst
            .constraint
            .max(rel(&jacobian(&q), &fd_jc))
            .max(rel(&jcdot_qd, &fd_jcdot_qd));

        // Task frames: position, Jacobian, J̇ q̇.
        for frame in 0..M::TASK_FRAMES.len() {
            let mut fk = FrameKinematics::zeros();
            m.frame_kinematics(frame, &q, &qd, &mut fk)
                .expect("frame kinematics");
            let position = |q: &SVector<f64, N>| m.frame_position(frame, q).expect("position");
            let task_jacobian = |q: &SVector<f64, N>| {
                let mut k = FrameKinematics::zeros();
                m.frame_kinematics(frame, q, &qd, &mut k)
                    .expect("kinematics");
                k.jacobian
            };
            let mut fd_j = SMatrix::<f64, 3, N>::zeros();
            for k in 0..N {
                let mut e = SVector::<f64, N>::zeros();
                e[k] = H;
                fd_j.set_column(k, &((position(&(q + e)) - position(&(q - e))) / (2.0 * H)));
            }
            let fd_jdot_qd =
                (task_jacobian(&(q + qd * H)) - task_jacobian(&(q - qd * H))) / (2.0 * H) * qd;
            worst.tasks = worst
                .tasks
                .max((fk.position - position(&q)).amax())
                .max(rel(&fk.jacobian, &fd_j))
                .max(rel(&fk.bias, &fd_jdot_qd));
        }
    }
    worst
}

fn report(name: &str, w: &Worst) {
    let f32_text = if w.f32_dynamics.is_nan() {
        "not run".to_string()
    } else {
        format!("{:.1e}", w.f32_dynamics)
    };
    println!(
        "{name}: FD rel. errors: dynamics {:.1e}, constraint {:.1e}, tasks {:.1e}; f32 vs f64 dynamics {f32_text}",
        w.dynamics, w.constraint, w.tasks
    );
    assert!(w.dynamics < 1e-6, "dynamics derivatives {}", w.dynamics);
    assert!(w.constraint < 1e-7, "constraint terms {}", w.constraint);
    assert!(w.tasks < 1e-7, "task terms {}", w.tasks);
    assert!(
        w.f32_dynamics.is_nan() || w.f32_dynamics < 1e-2,
        "f32 derivatives {}",
        w.f32_dynamics
    );
}

#[test]
fn reduced_model_derivatives_match_finite_differences() {
    report("scorpio-reduced", &check(&ScorpioReduced, true));
}

#[test]
fn full_model_derivatives_match_finite_differences() {
    report("scorpio", &check(&Scorpio, false));
}

#[test]
fn panda_derivatives_match_finite_differences() {
    report("panda", &check(&Panda, true));
}

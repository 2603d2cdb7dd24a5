//! Hierarchical WBC (6)–(12): the hierarchy property (12), the optimisation form (8) against
//! the closed form (9), classical operational-space control as the unconstrained fully actuated
//! special case, and the commanded task acceleration reached on an independent plant model.

use hmpc::plant::{constrained_acceleration, joint_torque};
use hmpc_core::model::{FrameKinematics, RobotModel};
use hmpc_core::task::{Axis, Task, TaskReference, TaskSet};
use hmpc_core::wbc::{single_task_optimal, Wbc, WbcSettings};
use hmpc_tests::planar::{free_arm, six_bar, six_bar_closed, SixBar};
use nalgebra::{SMatrix, SVector, Vector3};

/// A reference in selected coordinates (entry r = the task's r-th axis).
fn reference(p: [f64; 3], v: [f64; 3]) -> TaskReference<f64> {
    TaskReference {
        position: Vector3::from(p),
        velocity: Vector3::from(v),
        acceleration: Vector3::zeros(),
    }
}

fn six_bar_state() -> (SVector<f64, 5>, SVector<f64, 5>) {
    let q = six_bar_closed([0.9, -0.6, -0.8, -0.9, -1.0]);
    // Loop-consistent velocity: project a guess onto the null space of J_c.
    let mut jc = SMatrix::<f64, 2, 5>::zeros();
    six_bar().constraint_jacobian(&q, &mut jc);
    let guess = SVector::from([0.4, -0.7, 0.3, 0.2, -0.5]);
    let qd = guess - jc.transpose() * (jc * jc.transpose()).try_inverse().unwrap() * (jc * guess);
    (q, qd)
}

fn six_bar_tasks() -> TaskSet<f64, 2> {
    let mut tasks = TaskSet::new();
    tasks
        .push(Task::new("high", 3, &[Axis::X], &[40.0], &[2.0]).unwrap())
        .unwrap();
    tasks
        .push(Task::new("low", 1, &[Axis::Z], &[40.0], &[2.0]).unwrap())
        .unwrap();
    tasks
}

/// Task accelerations the plant (independent KKT dynamics) gives under torque `gamma`.
fn plant_task_acceleration(
    model: &SixBar,
    q: &SVector<f64, 5>,
    qd: &SVector<f64, 5>,
    gamma: &SVector<f64, 3>,
    frame: usize,
    axis: usize,
) -> f64 {
    let tau = joint_torque::<SixBar, 5, 3, 2>(gamma);
    let (qdd, _) = constrained_acceleration::<SixBar, 5, 3, 2>(model, q, qd, &tau, 0.0).unwrap();
    let mut kin = FrameKinematics::zeros();
    model.frame_kinematics(frame, q, qd, &mut kin).unwrap();
    (kin.jacobian * qdd + kin.bias)[axis]
}

#[test]
fn lower_priority_task_leaves_higher_task_acceleration_unchanged() {
    let model = six_bar();
    let (q, qd) = six_bar_state();
    let tasks = six_bar_tasks();
    let settings = WbcSettings::exact();
    let mut wbc = Wbc::<f64, 5, 3, 2, 2>::new();
    let refs_a = [
        reference([0.35, 0.0, 0.0], [0.1, 0.0, 0.0]),
        reference([0.2, 0.0, 0.0], [-0.3, 0.0, 0.0]),
    ];
    let gamma_a = *wbc
        .compute(&model, &tasks, &refs_a, &q, &qd, &settings)
        .unwrap();
    let cmd_high = wbc.terms[0].commanded_acceleration[0];
    let cmd_low = wbc.terms[1].commanded_acceleration[0];
    let high_a = plant_task_acceleration(&model, &q, &qd, &gamma_a, 3, 0);
    let low_a = plant_task_acceleration(&model, &q, &qd, &gamma_a, 1, 2);
    // Both tasks reached (3 DOF, 2 rows) on the independent plant model.
    assert!(
        (high_a - cmd_high).abs() < 1e-9 * (1.0 + cmd_high.abs()),
        "{high_a} vs {cmd_high}"
    );
    assert!(
        (low_a - cmd_low).abs() < 1e-8 * (1.0 + cmd_low.abs()),
        "{low_a} vs {cmd_low}"
    );

    // Only the higher task: same higher-task acceleration.
    let mut only = TaskSet::<f64, 2>::new();
    only.push(tasks.tasks()[0]).unwrap();
    let gamma_1 = *wbc
        .compute(&model, &only, &refs_a[..1], &q, &qd, &settings)
        .unwrap();
    let high_1 = plant_task_acceleration(&model, &q, &qd, &gamma_1, 3, 0);
    assert!((high_1 - high_a).abs() < 1e-9, "{high_1} vs {high_a}");

    // A very different low-priority command changes Γ but not the higher task (12).
    let refs_b = [refs_a[0], reference([-3.0, 0.0, 0.0], [5.0, 0.0, 0.0])];
    let gamma_b = *wbc
        .compute(&model, &tasks, &refs_b, &q, &qd, &settings)
        .unwrap();
    assert!((gamma_b - gamma_a).amax() > 1.0);
    let high_b = plant_task_acceleration(&model, &q, &qd, &gamma_b, 3, 0);
    assert!((high_b - high_a).abs() < 1e-9, "{high_b} vs {high_a}");

    // Damping the lower task (the scenario default) does not touch the higher task either.
    let gamma_d = *wbc
        .compute(&model, &tasks, &refs_b, &q, &qd, &WbcSettings::default())
        .unwrap();
    let high_d = plant_task_acceleration(&model, &q, &qd, &gamma_d, 3, 0);
    assert!((high_d - high_a).abs() < 1e-9, "{high_d} vs {high_a}");
    let gamma_b = *wbc
        .compute(&model, &tasks, &refs_b, &q, &qd, &settings)
        .unwrap();
    assert!((gamma_b - gamma_d).amax() > 0.0);

    // J_k N_{j-1} = 0 in torque space: 𝓜_k Z = 0 for every task above the projector.
    for k in 0..2 {
        let mz = wbc.terms[k].actuation * wbc.projector;
        assert!(mz.amax() < 1e-9, "task {k}: 𝓜 Z = {mz}");
    }
}

#[test]
fn single_task_closed_form_equals_optimisation_form() {
    let model = six_bar();
    let (q, qd) = six_bar_state();
    let mut tasks = TaskSet::<f64, 1>::new();
    tasks
        .push(
            Task::new(
                "tip-ish",
                2,
                &[Axis::X, Axis::Z],
                &[40.0, 40.0],
                &[2.0, 2.0],
            )
            .unwrap(),
        )
        .unwrap();
    let refs = [reference([0.5, -0.2, 0.0], [0.05, 0.1, 0.0])];
    let mut wbc = Wbc::<f64, 5, 3, 2, 1>::new();
    let gamma = *wbc
        .compute(&model, &tasks, &refs, &q, &qd, &WbcSettings::exact())
        .unwrap();
    let t = &wbc.terms[0];
    let actuation = SMatrix::<f64, 2, 3>::from_fn(|r, c| t.actuation[(r, c)]);
    let b = SVector::<f64, 2>::from_fn(|r, _| t.commanded_acceleration[r] - t.drift[r]);
    let gamma_opt = single_task_optimal::<f64, 3, 2, 5>(&wbc.weight, &actuation, &b).unwrap();
    assert!(
        (gamma - gamma_opt).amax() < 1e-9 * (1.0 + gamma.amax()),
        "{gamma} vs {gamma_opt}"
    );
    // (9) explicitly: Γ = Φ 𝓜ᵀ (𝓜 Φ 𝓜ᵀ)⁻¹ b.
    let phi = wbc.weight.try_inverse().unwrap();
    let gamma_9 = phi
        * actuation.transpose()
        * (actuation * phi * actuation.transpose())
            .try_inverse()
            .unwrap()
        * b;
    assert!((gamma - gamma_9).amax() < 1e-9 * (1.0 + gamma.amax()));
    // f32 gives the same torque to single-precision accuracy.
    let mut tasks32 = TaskSet::<f32, 1>::new();
    tasks32
        .push(
            Task::new(
                "tip-ish",
                2,
                &[Axis::X, Axis::Z],
                &[40.0, 40.0],
                &[2.0, 2.0],
            )
            .unwrap(),
        )
        .unwrap();
    let refs32 = [TaskReference {
        position: refs[0].position.cast(),
        velocity: refs[0].velocity.cast(),
        acceleration: Vector3::zeros(),
    }];
    let mut wbc32 = Wbc::<f32, 5, 3, 2, 1>::new();
    let g32 = *wbc32
        .compute(
            &model,
            &tasks32,
            &refs32,
            &q.cast(),
            &qd.cast(),
            &WbcSettings::exact(),
        )
        .unwrap();
    assert!(
        (g32.cast::<f64>() - gamma).amax() < 1e-3 * (1.0 + gamma.amax()),
        "{g32} vs {gamma}"
    );
}

#[test]
fn unconstrained_fully_actuated_wbc_is_classical_osc() {
    let model = free_arm();
    let q = SVector::from([0.3, 0.8, -0.5]);
    let qd = SVector::from([0.4, -0.2, 0.6]);
    let mut tasks = TaskSet::<f64, 2>::new();
    tasks
        .push(Task::new("tip", 2, &[Axis::X, Axis::Z], &[40.0, 30.0], &[2.0, 3.0]).unwrap())
        .unwrap();
    tasks
        .push(Task::new("elbow", 0, &[Axis::X], &[20.0], &[1.0]).unwrap())
        .unwrap();
    let refs = [
        reference([0.6, 0.3, 0.0], [0.1, -0.1, 0.0]),
        reference([0.2, 0.0, 0.0], [0.0, 0.0, 0.0]),
    ];
    let mut wbc = Wbc::<f64, 3, 3, 0, 2>::new();
    let gamma = *wbc
        .compute(&model, &tasks, &refs, &q, &qd, &WbcSettings::exact())
        .unwrap();

    // Classical prioritised OSC (Khatib 1987; Sentis & Khatib 2005), written out directly.
    let mut m = SMatrix::<f64, 3, 3>::zeros();
    let mut b = SVector::<f64, 3>::zeros();
    model.mass_matrix(&q, &mut m);
    model.bias(&q, &qd, &mut b);
    let mi = m.try_inverse().unwrap();
    let kin = |frame| {
        let mut k = FrameKinematics::zeros();
        model.frame_kinematics(frame, &q, &qd, &mut k).unwrap();
        k
    };
    let (k1, k2) = (kin(2), kin(0));
    let j1 = SMatrix::<f64, 2, 3>::from_rows(&[k1.jacobian.row(0), k1.jacobian.row(2)]);
    let jd1 = SVector::<f64, 2>::new(k1.bias[0], k1.bias[2]);
    let x1 = SVector::<f64, 2>::new(k1.position[0], k1.position[2]);
    let j2 = SMatrix::<f64, 1, 3>::from_rows(&[k2.jacobian.row(0)]);
    let a1 = SVector::<f64, 2>::new(
        40.0 * (0.6 - x1[0]) + 2.0 * (0.1 - (j1 * qd)[0]),
        30.0 * (0.3 - x1[1]) + 3.0 * (-0.1 - (j1 * qd)[1]),
    );
    let a2 = SVector::<f64, 1>::new(20.0 * (0.2 - k2.position[0]) + 1.0 * (0.0 - (j2 * qd)[0]));
    let lambda1 = (j1 * mi * j1.transpose()).try_inverse().unwrap();
    let f1 = lambda1 * (a1 - jd1 + j1 * mi * b);
    let jbar1 = mi * j1.transpose() * lambda1;
    let n1 = SMatrix::<f64, 3, 3>::identity() - jbar1 * j1;
    let j21 = j2 * n1;
    let lambda21 = (j21 * mi * j21.transpose()).try_inverse().unwrap();
    let f21 = lambda21
        * (a2 - SVector::<f64, 1>::new(k2.bias[0]) + j2 * mi * b - j2 * mi * j1.transpose() * f1);
    let gamma_osc = j1.transpose() * f1 + j21.transpose() * f21;
    assert!(
        (gamma - gamma_osc).amax() < 1e-9 * (1.0 + gamma.amax()),
        "{gamma} vs {gamma_osc}"
    );
}

#[test]
fn bad_inputs_are_errors() {
    let model = six_bar();
    let (q, qd) = six_bar_state();
    let tasks = six_bar_tasks();
    let mut wbc = Wbc::<f64, 5, 3, 2, 2>::new();
    let refs = [reference([0.35, 0.0, 0.0], [0.0; 3])];
    assert!(wbc
        .compute(&model, &tasks, &refs, &q, &qd, &WbcSettings::exact())
        .is_err());
    let nan_refs = [reference([f64::NAN, 0.0, 0.0], [0.0; 3]), refs[0]];
    assert!(wbc
        .compute(&model, &tasks, &nan_refs, &q, &qd, &WbcSettings::exact())
        .is_err());
    assert!(Task::<f64>::new("x", 0, &[Axis::X, Axis::X], &[1.0, 1.0], &[1.0, 1.0]).is_err());
    assert!(Task::<f64>::new("x", 0, &[Axis::X], &[-1.0], &[1.0]).is_err());
    let mut bad = TaskSet::<f64, 1>::new();
    bad.push(Task::new("nowhere", 7, &[Axis::X], &[1.0], &[1.0]).unwrap())
        .unwrap();
    let mut wbc1 = Wbc::<f64, 5, 3, 2, 1>::new();
    assert!(wbc1
        .compute(&model, &bad, &refs, &q, &qd, &WbcSettings::exact())
        .is_err());
}

#[test]
fn optimisation_form_names_a_rank_deficient_task() {
    // Two equal rows of 𝓜: the KKT system of (8) is singular, reported as such.
    let weight = SMatrix::<f64, 3, 3>::identity();
    let actuation = SMatrix::<f64, 2, 3>::new(1.0, 2.0, 0.5, 1.0, 2.0, 0.5);
    let b = SVector::<f64, 2>::new(1.0, 1.0);
    assert_eq!(
        single_task_optimal::<f64, 3, 2, 5>(&weight, &actuation, &b),
        Err(hmpc_core::wbc::WbcError::SingularKkt)
    );
}

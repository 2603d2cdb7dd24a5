//! The WBC on Scorpio in f32 (the firmware's precision) agrees with f64 along the paper run's
//! states, and its torque reaches the commanded wrist acceleration on the independent plant.

use hmpc::plant::{constrained_acceleration, joint_torque};
use hmpc::run::run;
use hmpc::scenario::{Scenario, K, NA, NC, NQ};
use hmpc::wbc_run::WbcController;
use hmpc_core::model::{FrameKinematics, RobotModel};
use hmpc_core::models::ScorpioReduced;
use hmpc_core::task::{Task, TaskSet, TaskTrajectory};
use hmpc_core::wbc::{Wbc, WbcSettings};
use nalgebra::SVector;

#[test]
fn f32_wbc_matches_f64_and_reaches_the_wrist_command() {
    let scenario = Scenario::paper();
    let record = run(&scenario, &mut WbcController::new(), &mut |_, _| {}).unwrap();
    let mut tasks32 = TaskSet::<f32, K>::new();
    for t in scenario.tasks.tasks() {
        tasks32
            .push(Task::new(t.name, t.frame, t.axes(), &[40.0, 40.0], &[2.0, 2.0]).unwrap())
            .unwrap();
    }
    let traj32 = hmpc_core::mpc::scorpio::paper_trajectory::<f32>();
    let mut wbc64 = Wbc::<f64, NQ, NA, NC, K>::new();
    let mut wbc32 = Wbc::<f32, NQ, NA, NC, K>::new();
    let (mut worst_rel, mut worst_wrist): (f64, f64) = (0.0, 0.0);
    for s in record.samples.iter().step_by(5) {
        let (q, qd) = (
            SVector::<f64, NQ>::from_column_slice(&s.q),
            SVector::<f64, NQ>::from_column_slice(&s.qd),
        );
        let refs64: Vec<_> = (0..K)
            .map(|k| scenario.trajectory.reference(k, s.t).unwrap())
            .collect();
        let refs32: Vec<_> = (0..K)
            .map(|k| traj32.reference(k, s.t as f32).unwrap())
            .collect();
        let g64 = *wbc64
            .compute(
                &scenario.model,
                &scenario.tasks,
                &refs64,
                &q,
                &qd,
                &WbcSettings::default(),
            )
            .unwrap();
        let g32 = *wbc32
            .compute(
                &scenario.model,
                &tasks32,
                &refs32,
                &q.cast(),
                &qd.cast(),
                &WbcSettings::default(),
            )
            .unwrap();
        worst_rel = worst_rel.max((g32.cast::<f64>() - g64).amax() / (1.0 + g64.amax()));
        // Independent check: the plant's KKT dynamics under Γ give the commanded wrist acceleration.
        let tau = joint_torque::<ScorpioReduced, NQ, NA, NC>(&g64);
        let (qdd, _) = constrained_acceleration::<ScorpioReduced, NQ, NA, NC>(
            &scenario.model,
            &q,
            &qd,
            &tau,
            0.0,
        )
        .unwrap();
        let mut kin = FrameKinematics::zeros();
        scenario
            .model
            .frame_kinematics(ScorpioReduced::WRIST, &q, &qd, &mut kin)
            .unwrap();
        let acc = kin.jacobian * qdd + kin.bias;
        let cmd = wbc64.terms[0].commanded_acceleration;
        worst_wrist = worst_wrist
            .max((acc[0] - cmd[0]).abs())
            .max((acc[1] - cmd[1]).abs());
    }
    println!("f32 vs f64 Γ: max relative difference {worst_rel:.2e}; wrist acceleration error {worst_wrist:.2e} m/s²");
    assert!(worst_rel < 1e-3, "{worst_rel}");
    assert!(worst_wrist < 1e-8, "{worst_wrist}");
}

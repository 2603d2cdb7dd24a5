//! The `paper-initial` configuration reproduces the paper's initial task positions (§IV) with
//! both parallelogram loops closed, on the reduced and the full Scorpio model.

use hmpc_core::model::RobotModel;
use hmpc_core::models::{Scorpio, ScorpioReduced};
use nalgebra::SVector;

/// The paper's initial elbow (x, z) and wrist (x, y), metres.
const ELBOW_XZ: [f64; 2] = [0.0780, -0.3622];
const WRIST_XY: [f64; 2] = [0.0531, -0.4634];
/// The tolerance on each coordinate.
const TOLERANCE: f64 = 1e-4;

fn check<M: RobotModel<NQ, NA, NC>, const NQ: usize, const NA: usize, const NC: usize>(
    model: &M,
    q: [f64; NQ],
) -> (f64, f64) {
    let q = SVector::<f64, NQ>::from(q);
    let elbow = model
        .frame_position(M::frame_index("elbow").expect("elbow frame"), &q)
        .expect("elbow position");
    let wrist = model
        .frame_position(M::frame_index("wrist").expect("wrist frame"), &q)
        .expect("wrist position");
    let task_error = [
        elbow.x - ELBOW_XZ[0],
        elbow.z - ELBOW_XZ[1],
        wrist.x - WRIST_XY[0],
        wrist.y - WRIST_XY[1],
    ]
    .iter()
    .fold(0.0f64, |m, e| m.max(e.abs()));
    let mut residual = SVector::<f64, NC>::zeros();
    model.loop_residual(&q, &mut residual);
    (task_error, residual.amax())
}

#[test]
fn reduced_model_reaches_paper_initial_task_positions_with_loops_closed() {
    let (task, loops) = check(&ScorpioReduced, ScorpioReduced::PAPER_INITIAL);
    println!("scorpio-reduced: max task error {task:.3e} m, max loop residual {loops:.3e} m");
    assert!(task < TOLERANCE, "task error {task}");
    assert!(loops < 1e-12, "loop residual {loops}");
}

#[test]
fn full_model_reaches_paper_initial_task_positions_with_loops_closed() {
    let (task, loops) = check(&Scorpio, Scorpio::PAPER_INITIAL);
    println!("scorpio: max task error {task:.3e} m, max loop residual {loops:.3e} m");
    assert!(task < TOLERANCE, "task error {task}");
    assert!(loops < 1e-12, "loop residual {loops}");
}

#[test]
fn f32_kinematics_agree_with_f64_at_paper_initial() {
    let q64 = SVector::<f64, 8>::from(ScorpioReduced::PAPER_INITIAL);
    let q32 = q64.cast::<f32>();
    let mut worst = 0.0f64;
    for frame in 0..ScorpioReduced::TASK_FRAMES.len() {
        let p64 = ScorpioReduced.frame_position(frame, &q64).expect("f64");
        let p32 = ScorpioReduced.frame_position(frame, &q32).expect("f32");
        worst = worst.max((p32.cast::<f64>() - p64).amax());
    }
    let mut jc64 = nalgebra::SMatrix::<f64, 4, 8>::zeros();
    let mut jc32 = nalgebra::SMatrix::<f32, 4, 8>::zeros();
    ScorpioReduced.constraint_jacobian(&q64, &mut jc64);
    ScorpioReduced.constraint_jacobian(&q32, &mut jc32);
    worst = worst.max((jc32.cast::<f64>() - jc64).amax());
    println!("f32 vs f64 task positions and J_c at paper-initial: {worst:.1e}");
    assert!(worst < 1e-6, "{worst}");
}

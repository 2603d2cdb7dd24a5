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

//! Piecewise-linear references (`hmpc_core::waypoints`): two waypoints are the paper's straight
//! line bit for bit, more are continuous in position with the segment's constant velocity, and
//! bad waypoints are refused by name.

use hmpc_core::mpc::scorpio;
use hmpc_core::task::TaskTrajectory;
use hmpc_core::waypoints::{WaypointError, Waypoints};
use nalgebra::SVector;

#[test]
fn two_waypoints_are_the_linear_trajectory_bit_for_bit() {
    let line = scorpio::paper_trajectory::<f64>();
    let mut w = Waypoints::<f64, 2, 4>::new();
    for k in 0..2 {
        w.push(k, line.t0, line.start[k]).unwrap();
        w.push(k, line.tf, line.end[k]).unwrap();
    }
    for i in -5..=100 {
        let t = i as f64 * 0.01;
        for k in 0..2 {
            assert_eq!(w.reference(k, t), line.reference(k, t), "task {k}, t = {t}");
        }
    }
    assert_eq!(w.reference(2, 0.0), None);
}

#[test]
fn several_waypoints_are_continuous_with_each_segments_velocity() {
    let p = |x: f64, y: f64| SVector::<f64, 3>::new(x, y, 0.0);
    let mut w = Waypoints::<f64, 1, 4>::new();
    w.push(0, 0.5, p(0.0, 0.0)).unwrap();
    w.push(0, 1.0, p(1.0, 0.0)).unwrap();
    w.push(0, 3.0, p(1.0, 4.0)).unwrap();
    let at = |t: f64| w.reference(0, t).unwrap();
    // At rest before the first and from the last waypoint on.
    assert_eq!(at(0.0).position, p(0.0, 0.0));
    assert_eq!(at(0.0).velocity, p(0.0, 0.0));
    assert_eq!(at(5.0).position, p(1.0, 4.0));
    assert_eq!(at(5.0).velocity, p(0.0, 0.0));
    // Each segment at its own constant velocity, the waypoints passed exactly.
    assert_eq!(at(0.75).position, p(0.5, 0.0));
    assert_eq!(at(0.75).velocity, p(2.0, 0.0));
    assert_eq!(at(1.0).position, p(1.0, 0.0));
    assert_eq!(at(2.0).position, p(1.0, 2.0));
    assert_eq!(at(2.0).velocity, p(0.0, 2.0));
    assert_eq!(at(2.0).acceleration, p(0.0, 0.0));
    for i in 0..300 {
        let t = i as f64 * 0.01;
        let jump = (at(t + 1e-9).position - at(t).position).norm();
        assert!(jump < 1e-8, "jump {jump} at t = {t}");
    }
}

#[test]
fn bad_waypoints_are_refused() {
    let p = SVector::<f64, 3>::zeros();
    let mut w = Waypoints::<f64, 1, 2>::new();
    assert_eq!(w.push(1, 0.0, p), Err(WaypointError::UnknownTask));
    assert_eq!(w.push(0, f64::NAN, p), Err(WaypointError::NonFinite));
    let mut bad = p;
    bad[2] = f64::INFINITY;
    assert_eq!(w.push(0, 0.0, bad), Err(WaypointError::NonFinite));
    w.push(0, 0.0, p).unwrap();
    assert_eq!(w.push(0, 0.0, p), Err(WaypointError::TimeNotIncreasing));
    assert_eq!(w.push(0, -1.0, p), Err(WaypointError::TimeNotIncreasing));
    w.push(0, 1.0, p).unwrap();
    assert_eq!(w.push(0, 2.0, p), Err(WaypointError::CapacityExceeded));
    assert_eq!(w.of(0).len(), 2);
    assert!(w.of(3).is_empty());
}

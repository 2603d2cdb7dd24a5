//! What the WBC refuses, one input at a time, and what it ignores: each damping or tolerance
//! setting negative on its own is `BadSettings`; a non-finite position, velocity or
//! acceleration of a reference on its own is `NonFinite`, also in a slot its task does not use
//! (a corrupt reference is refused whole, before it can reach anything); finite values in the
//! unused slots of a task with fewer rows than `MAX_TASK_DIM` never reach the task's terms or
//! the torque.

use hmpc_core::models::Panda;
use hmpc_core::task::{Axis, Task, TaskReference, TaskSet};
use hmpc_core::wbc::{Wbc, WbcError, WbcSettings};
use nalgebra::SVector;

type PandaWbc = Wbc<f64, 7, 7, 0, 2>;

/// The end effector (x, y, z) over the elbow (x, y: two rows of three slots).
fn tasks() -> TaskSet<f64, 2> {
    let mut set = TaskSet::new();
    let xyz = [Axis::X, Axis::Y, Axis::Z];
    set.push(Task::new("ee", Panda::EE, &xyz, &[200.0; 3], &[28.0; 3]).unwrap())
        .unwrap();
    set.push(Task::new("elbow", Panda::ELBOW, &xyz[..2], &[40.0; 2], &[2.0; 2]).unwrap())
        .unwrap();
    set
}

fn references() -> [TaskReference<f64>; 2] {
    let mut ee = TaskReference::at_rest(SVector::from([0.35, 0.02, 0.45]));
    ee.velocity = SVector::from([0.1, -0.05, 0.02]);
    ee.acceleration = SVector::from([0.3, 0.1, -0.2]);
    let mut elbow = TaskReference::at_rest(SVector::from([-0.2, 0.1, 0.0]));
    elbow.velocity = SVector::from([0.05, 0.02, 0.0]);
    elbow.acceleration = SVector::from([-0.1, 0.2, 0.0]);
    [ee, elbow]
}

fn state() -> (SVector<f64, 7>, SVector<f64, 7>) {
    let q = SVector::from(Panda::READY) + SVector::from([0.1, -0.05, 0.2, 0.1, -0.3, 0.2, 0.1]);
    let qd = SVector::from([0.3, -0.2, 0.8, 0.1, -1.5, 0.4, 2.0]);
    (q, qd)
}

fn compute(
    wbc: &mut PandaWbc,
    refs: &[TaskReference<f64>],
    settings: &WbcSettings<f64>,
) -> Result<SVector<f64, 7>, WbcError> {
    let (q, qd) = state();
    wbc.compute(&Panda, &tasks(), refs, &q, &qd, settings)
        .copied()
}

#[test]
fn each_negative_damping_or_tolerance_alone_is_refused() {
    let good = WbcSettings::<f64>::default();
    let mut wbc = Box::new(PandaWbc::new());
    assert!(compute(&mut wbc, &references(), &good).is_ok());
    let cases: [(&str, WbcSettings<f64>); 4] = [
        (
            "top_task_damping",
            WbcSettings {
                top_task_damping: -1e-3,
                ..good
            },
        ),
        (
            "lower_task_damping",
            WbcSettings {
                lower_task_damping: -1e-3,
                ..good
            },
        ),
        (
            "relative_tolerance",
            WbcSettings {
                relative_tolerance: -1e-9,
                ..good
            },
        ),
        (
            "joint_damping",
            WbcSettings {
                joint_damping: -1.0,
                ..good
            },
        ),
    ];
    for (name, settings) in cases {
        assert_eq!(
            compute(&mut wbc, &references(), &settings),
            Err(WbcError::BadSettings),
            "{name}"
        );
    }
}

#[test]
fn each_non_finite_reference_part_alone_is_refused() {
    let mut wbc = Box::new(PandaWbc::new());
    for task in 0..2 {
        for part in 0..3 {
            let refs = references();
            // Row 1 is used by both tasks; row 2 by the end effector only.
            for slot in [1, 2] {
                let mut refs = refs;
                let v = match part {
                    0 => &mut refs[task].position,
                    1 => &mut refs[task].velocity,
                    _ => &mut refs[task].acceleration,
                };
                v[slot] = f64::NAN;
                assert_eq!(
                    compute(&mut wbc, &refs, &WbcSettings::default()),
                    Err(WbcError::NonFinite),
                    "task {task}, part {part}, slot {slot}"
                );
            }
        }
    }
}

/// The elbow has two rows; whatever its reference holds in the third slot is not part of it.
#[test]
fn the_unused_reference_slots_of_a_smaller_task_change_nothing() {
    let settings = WbcSettings::default();
    let mut clean = Box::new(PandaWbc::new());
    let torque = compute(&mut clean, &references(), &settings).unwrap();
    let mut refs = references();
    refs[1].position[2] = 5.0;
    refs[1].velocity[2] = -3.0;
    refs[1].acceleration[2] = 7.0;
    let mut dirty = Box::new(PandaWbc::new());
    assert_eq!(compute(&mut dirty, &refs, &settings).unwrap(), torque);
    let terms = &dirty.terms[1];
    assert_eq!(terms.error[2], 0.0);
    assert_eq!(terms.commanded_acceleration[2], 0.0);
    assert_eq!(terms.error, clean.terms[1].error);
}

//! `hmpc_core::mpc_types!` derives every size from the robot, the horizon and the task rows:
//! the Scorpio layouts equal the sizes the paper's aliases were written with by hand (before
//! the macro), and a Panda layout (no loop closures, 3-D tasks) builds a controller.

use hmpc_core::models::Panda;
use hmpc_core::mpc::scorpio::{force10, np10, np20, np5};
use hmpc_core::task::{Axis, Task, TaskSet};

hmpc_core::mpc_types! {
    /// The Panda: end effector (x, y, z) ≫ elbow (x, y, z).
    mod panda10 {
        robot: Panda,
        horizon: 10,
        task_rows: [3, 3],
        stage: eliminated,
    }
}

#[test]
fn scorpio_layouts_match_the_hand_derived_sizes() {
    // (NZ, NEQ, NH, NRH, NQL) as the aliases of hmpc_core::mpc::scorpio had them.
    let sizes = |nz, neq, nh, nrh, nql| (nz, neq, nh, nrh, nql);
    assert_eq!(
        (np10::NZ, np10::NEQ, np10::NH, np10::NRH, np10::NQL),
        sizes(41, 0, 9, 2, 18)
    );
    assert_eq!(
        (np5::NZ, np5::NEQ, np5::NH, np5::NRH, np5::NQL),
        sizes(21, 0, 4, 2, 8)
    );
    assert_eq!(
        (np20::NZ, np20::NEQ, np20::NH, np20::NRH, np20::NQL),
        sizes(81, 0, 19, 2, 38)
    );
    assert_eq!(
        (
            force10::NZ,
            force10::NEQ,
            force10::NH,
            force10::NRH,
            force10::NQL
        ),
        sizes(81, 40, 9, 2, 18)
    );
    assert_eq!(
        (np10::NQ, np10::NA, np10::NC, np10::NX, np10::NU),
        (8, 4, 4, 16, 8)
    );
    assert_eq!((np10::NT, np10::K, np10::NG), (4, 2, 0));
}

#[test]
fn a_panda_layout_builds_a_controller() {
    assert_eq!((panda10::NQ, panda10::NA, panda10::NC), (7, 7, 0));
    assert_eq!((panda10::NV, panda10::NZ, panda10::NT), (7, 71, 6));
    assert_eq!((panda10::NH, panda10::NRH, panda10::NQL), (9, 3, 27));
    let xyz = [Axis::X, Axis::Y, Axis::Z];
    let gains = [40.0; 3];
    let damping = [2.0; 3];
    let mut tasks = TaskSet::<f64, { panda10::K }>::new();
    tasks
        .push(Task::new("ee", Panda::EE, &xyz, &gains, &damping).unwrap())
        .unwrap();
    tasks
        .push(Task::new("elbow", Panda::ELBOW, &xyz, &gains, &damping).unwrap())
        .unwrap();
    // The settings do not depend on the robot or the tasks: the paper's serve the Panda; the
    // controller stacks its rows from the task set.
    let settings: panda10::Settings<f64> = hmpc_core::mpc::scorpio::paper_settings();
    let mpc = Box::new(panda10::Mpc::<f64>::new(settings, tasks));
    assert_eq!(mpc.plan_start(), 0);
    let rows = mpc.task_rows().unwrap();
    assert_eq!(
        rows.map(|r| (r.frame, r.axis, r.level)),
        [
            (Panda::EE, 0, 0),
            (Panda::EE, 1, 0),
            (Panda::EE, 2, 0),
            (Panda::ELBOW, 0, 1),
            (Panda::ELBOW, 1, 1),
            (Panda::ELBOW, 2, 1),
        ]
    );
    let _solver = Box::new(panda10::Solver::<f64>::new(Default::default()));
    assert_eq!(
        panda10::WORKSPACE,
        hmpc_core::mpc::solver::workspace_len(71, 0, 0, 9, 3)
    );
}

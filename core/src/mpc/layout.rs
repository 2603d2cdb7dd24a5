//! Every size of a controller, derived once from what a user chooses: the robot, the horizon
//! `N_p`, the rows of each task by priority, the stage form and whether joint-velocity limits
//! are rows of the QCQP.
//!
//! [`Mpc`](crate::mpc::controller::Mpc) takes 19 const parameters because stable Rust cannot
//! compute array lengths from other const parameters of a type (`generic_const_exprs` is
//! unstable), so a type-level derivation is not available; and generating the sizes with the
//! model (models-gen) would tie the horizon and the tasks, which a user tunes, to the robot's
//! generated file. Hence a macro: [`mpc_types!`](crate::mpc_types) writes a module with each
//! derived size as a constant, computed by the functions below (the one definition of each
//! relation), and the controller, solver, settings, task-set and nominal types with those
//! sizes. The controller checks the relations again at compile time.
//!
//! ```
//! hmpc_core::mpc_types! {
//!     /// The paper's controller: wrist (x, y) ≫ elbow (x, z), ten stages, F_c eliminated.
//!     pub mod paper {
//!         robot: hmpc_core::models::ScorpioReduced,
//!         horizon: 10,
//!         task_rows: [2, 2],
//!         stage: eliminated,
//!     }
//! }
//! assert_eq!((paper::NZ, paper::NH, paper::NRH, paper::NQL), (41, 9, 2, 18));
//! let solver = paper::Solver::<f64>::new(Default::default());
//! # let _ = solver;
//! ```

/// How a stage carries the loop-closure force `F_c` (see [`crate::mpc::stage`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StageForm {
    /// `F_c` eliminated through the linearised loop closure: `NA` inputs per stage, no
    /// equalities (the default, half the variables).
    Eliminated,
    /// `F_c` kept as variables with `NC` equalities per stage (the paper's `u = [Γ; F_c]`).
    Force,
}

/// State size `NX = 2 NQ` (`[q; q̇]`).
pub const fn state_size(nq: usize) -> usize {
    2 * nq
}

/// Nominal input size `NU = NA + NC` (`[Γ; F_c]`).
pub const fn input_size(na: usize, nc: usize) -> usize {
    na + nc
}

/// Variables per stage `NV`.
pub const fn stage_inputs(na: usize, nc: usize, form: StageForm) -> usize {
    match form {
        StageForm::Eliminated => na,
        StageForm::Force => na + nc,
    }
}

/// Equality rows per stage `NE`.
pub const fn stage_equalities(nc: usize, form: StageForm) -> usize {
    match form {
        StageForm::Eliminated => 0,
        StageForm::Force => nc,
    }
}

/// Condensed variables `NZ = N_p NV + 1`: the stage inputs and the hierarchy slack.
pub const fn condensed_variables(np: usize, nv: usize) -> usize {
    np * nv + 1
}

/// Entries of the condenser's cached stage Hessian `NZP = NZ (NZ + 1) / 2`: the lower triangle
/// of the symmetric `NZ × NZ` matrix ([`crate::mpc::condense::PackedLower`]).
pub const fn packed_triangle(nz: usize) -> usize {
    nz * (nz + 1) / 2
}

/// Entries of the condenser's cached hierarchy rows `NGR = NT NV N_p (N_p + 1) / 2`: `G_i =
/// J_i S_i^q` has `NT` rows and `i NV` columns that can be non-zero at states `1 … N_p`
/// ([`crate::mpc::condense::StateRows`]).
pub const fn state_rows_len(nt: usize, nv: usize, np: usize) -> usize {
    nt * nv * (np * (np + 1) / 2)
}

/// Equality rows of the horizon `NEQ = N_p NE`.
pub const fn horizon_equalities(np: usize, ne: usize) -> usize {
    np * ne
}

/// Inequality rows `NG`: `|q̇_j| ≤ v_max` on every predicted state, two per joint and stage,
/// when velocity limits are rows; none otherwise.
pub const fn velocity_rows(nq: usize, np: usize, velocity_limits: bool) -> usize {
    if velocity_limits {
        2 * nq * np
    } else {
        0
    }
}

/// Stacked task rows `NT`.
pub const fn stacked_rows(task_rows: &[usize]) -> usize {
    let mut total = 0;
    let mut k = 0;
    while k < task_rows.len() {
        total += task_rows[k];
        k += 1;
    }
    total
}

/// Hierarchy constraints `NH`: one per pair of consecutive priority levels at every state whose
/// joint positions depend on the inputs, `x_2 … x_{N_p}` under explicit Euler
/// ([`crate::mpc::condense`]), so `(K − 1)(N_p − 1)`.
pub const fn hierarchy_constraints(np: usize, tasks: usize) -> usize {
    if tasks < 2 || np < 2 {
        0
    } else {
        (tasks - 1) * (np - 1)
    }
}

/// Rank of a hierarchy constraint `NRH`: the rows of its higher task, at most those of any
/// task above the lowest.
pub const fn hierarchy_rank(task_rows: &[usize]) -> usize {
    match task_rows.split_last() {
        Some((_, above_the_lowest)) => max_task_rows(above_the_lowest),
        None => 0,
    }
}

/// The most rows any task has.
pub const fn max_task_rows(task_rows: &[usize]) -> usize {
    let mut most = 0;
    let mut k = 0;
    while k < task_rows.len() {
        if task_rows[k] > most {
            most = task_rows[k];
        }
        k += 1;
    }
    most
}

/// Whether every task has 1 to [`crate::task::MAX_TASK_DIM`] rows.
pub const fn valid_task_rows(task_rows: &[usize]) -> bool {
    let mut k = 0;
    while k < task_rows.len() {
        if task_rows[k] == 0 || task_rows[k] > crate::task::MAX_TASK_DIM {
            return false;
        }
        k += 1;
    }
    !task_rows.is_empty()
}

/// Declares the controller types of one robot, horizon and task layout, with every derived
/// size computed (see [the module documentation](crate::mpc::layout)).
///
/// ```text
/// hmpc_core::mpc_types! {
///     pub mod NAME {
///         robot: TYPE,               // a generated model (its inherent NQ, NA, NC), named
///                                    // as the enclosing module sees it
///         horizon: N_P,              // stages
///         task_rows: [ROWS, ...],    // rows of each task, highest priority first
///         stage: eliminated | force, // F_c eliminated (default choice) or kept
///         velocity_limits: false,    // optional: |q̇| ≤ v_max as QCQP rows (NG = 2 NQ N_p)
///     }
/// }
/// ```
///
/// The module holds `Robot`, the constants `NQ NA NC NX NU NV NE NT K NP NZ NEQ NG NH NRH NQL
/// NZP NGR`
/// and `WORKSPACE` (the solver's), and the types `Mpc<T>`, `Solver<T>`, `Settings<T>`,
/// `Tasks<T>`, `State<T>`, `Torque<T>` and `NominalStage<T>`. A task layout the controller
/// cannot hold (no task, a task with 0 or more than 3 rows, a horizon of 0) fails to compile.
#[macro_export]
macro_rules! mpc_types {
    (
        $(#[$meta:meta])*
        $vis:vis mod $name:ident {
            robot: $robot:ty,
            horizon: $np:expr,
            task_rows: [$($rows:expr),+ $(,)?],
            stage: $form:ident
            $(, velocity_limits: $velocity:expr)?
            $(,)?
        }
    ) => {
        $(#[$meta])*
        #[allow(dead_code)]
        $vis mod $name {
            #[allow(unused_imports)]
            use super::*;
            use $crate::mpc::layout as layout;

            /// The robot.
            pub type Robot = $robot;
            /// Rows of each task, highest priority first.
            pub const TASK_ROWS: &[usize] = &[$($rows),+];
            /// Tree joints.
            pub const NQ: usize = <$robot>::NQ;
            /// Actuated joints.
            pub const NA: usize = <$robot>::NA;
            /// Constraint rows of the robot (loop closures, mimic joints).
            pub const NC: usize = <$robot>::NC;
            /// State size `2 NQ`.
            pub const NX: usize = layout::state_size(NQ);
            /// Nominal input size `NA + NC`.
            pub const NU: usize = layout::input_size(NA, NC);
            /// How a stage carries `F_c`.
            pub const FORM: layout::StageForm = $crate::mpc_types!(@form $form);
            /// Variables per stage.
            pub const NV: usize = layout::stage_inputs(NA, NC, FORM);
            /// Equality rows per stage.
            pub const NE: usize = layout::stage_equalities(NC, FORM);
            /// Stacked task rows.
            pub const NT: usize = layout::stacked_rows(TASK_ROWS);
            /// Tasks (priority levels).
            pub const K: usize = TASK_ROWS.len();
            /// Horizon `N_p`.
            pub const NP: usize = $np;
            /// Condensed variables `N_p NV + 1`.
            pub const NZ: usize = layout::condensed_variables(NP, NV);
            /// Equality rows of the horizon.
            pub const NEQ: usize = layout::horizon_equalities(NP, NE);
            /// Velocity-limit rows.
            pub const NG: usize =
                layout::velocity_rows(NQ, NP, false $(|| $velocity)?);
            /// Hierarchy constraints.
            pub const NH: usize = layout::hierarchy_constraints(NP, K);
            /// Rank of a hierarchy constraint.
            pub const NRH: usize = layout::hierarchy_rank(TASK_ROWS);
            /// Factor columns of the hierarchy constraints `NH NRH`.
            pub const NQL: usize = NH * NRH;
            /// Entries of the condenser's packed stage Hessian.
            pub const NZP: usize = layout::packed_triangle(NZ);
            /// Entries of the condenser's packed hierarchy rows.
            pub const NGR: usize = layout::state_rows_len(NT, NV, NP);
            /// The solver's workspace length.
            pub const WORKSPACE: usize =
                $crate::mpc::solver::workspace_len(NZ, NEQ, NG, NH, NRH);
            const _: () = assert!(
                layout::valid_task_rows(TASK_ROWS),
                "every task has 1 to 3 rows"
            );
            const _: () = assert!(NP > 0, "the horizon has at least one stage");

            /// The controller.
            pub type Mpc<T> = $crate::mpc::controller::Mpc<
                T, NQ, NA, NC, NX, NU, NV, NE, NT, K, NP, NZ, NEQ, NG, NH, NRH, NQL, NZP, NGR,
            >;
            /// Its QCQP solver.
            pub type Solver<T> = $crate::mpc::solver::IpmSolver<T, WORKSPACE>;
            /// Its QCQP solver with the workspace on the stack during each solve
            /// ([`crate::mpc::solver::StackIpmSolver`]).
            pub type StackSolver<T> = $crate::mpc::solver::StackIpmSolver<T, WORKSPACE>;
            /// Its settings.
            pub type Settings<T> = $crate::mpc::controller::MpcSettings<T, NA>;
            /// Its task set.
            pub type Tasks<T> = $crate::task::TaskSet<T, K>;
            /// A state `[q; q̇]`.
            pub type State<T> = $crate::nalgebra::SVector<T, NX>;
            /// The actuated torques.
            pub type Torque<T> = $crate::nalgebra::SVector<T, NA>;
            /// A stage of the nominal (IK + WBC).
            pub type NominalStage<T> = $crate::nominal::NominalStage<T, NQ, NA, NC, K>;
        }
    };
    (@form eliminated) => { $crate::mpc::layout::StageForm::Eliminated };
    (@form force) => { $crate::mpc::layout::StageForm::Force };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_size_function_on_a_layout_with_distinct_sizes() {
        assert_eq!(state_size(4), 8);
        assert_eq!(input_size(4, 3), 7);
        assert_eq!(stage_inputs(4, 3, StageForm::Eliminated), 4);
        assert_eq!(stage_inputs(4, 3, StageForm::Force), 7);
        assert_eq!(stage_equalities(3, StageForm::Eliminated), 0);
        assert_eq!(stage_equalities(3, StageForm::Force), 3);
        assert_eq!(condensed_variables(10, 4), 41);
        assert_eq!(horizon_equalities(10, 3), 30);
        assert_eq!(packed_triangle(41), 861);
        assert_eq!(packed_triangle(1), 1);
        // States 1 … 3 of 2 rows with 4, 8 and 12 columns (4 inputs per stage).
        assert_eq!(state_rows_len(2, 4, 3), 48);
        assert_eq!(velocity_rows(4, 10, true), 80);
        assert_eq!(velocity_rows(4, 10, false), 0);
        assert_eq!(stacked_rows(&[2, 3, 1]), 6);
        assert_eq!(stacked_rows(&[]), 0);
        assert_eq!(max_task_rows(&[1, 3, 2]), 3);
        assert_eq!(max_task_rows(&[]), 0);
        // The higher tasks' rows: the lowest task (3 rows here) does not count.
        assert_eq!(hierarchy_rank(&[2, 1, 3]), 2);
        assert_eq!(hierarchy_rank(&[3]), 0);
        assert_eq!(hierarchy_rank(&[]), 0);
    }

    #[test]
    fn hierarchy_constraints_need_two_levels_and_two_states() {
        // (K − 1)(N_p − 1), and none without two priority levels or two states, also for
        // K = 0 or N_p = 0, where the product would underflow.
        assert_eq!(hierarchy_constraints(10, 2), 9);
        assert_eq!(hierarchy_constraints(10, 3), 18);
        assert_eq!(hierarchy_constraints(10, 1), 0);
        assert_eq!(hierarchy_constraints(10, 0), 0);
        assert_eq!(hierarchy_constraints(2, 3), 2);
        assert_eq!(hierarchy_constraints(1, 3), 0);
        assert_eq!(hierarchy_constraints(0, 3), 0);
    }

    #[test]
    fn a_task_layout_is_valid_with_one_to_three_rows_per_task() {
        assert!(valid_task_rows(&[2, 3, 1]));
        assert!(!valid_task_rows(&[]));
        assert!(!valid_task_rows(&[2, 0]));
        assert!(!valid_task_rows(&[crate::task::MAX_TASK_DIM + 1, 1]));
        assert!(valid_task_rows(&[crate::task::MAX_TASK_DIM]));
    }
}

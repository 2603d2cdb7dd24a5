//! The paper scenario's MPC step (`N_p = 10`, `N_e = 3`, force eliminated) on the crate's
//! QCQP solver (active-set method, interior point as the fallback), against a state
//! sequence: the host's closed-loop run shipped as data (`data/mpc_states.rs`), or, without a
//! recording, the nominal trajectory's states.
//!
//! The nominal table (`N + N_p + 1` IK/WBC stages) is the f64 one of the host, shipped in
//! flash ([`crate::nominal`]). Each step times `Mpc::step` as a whole; [`TimedSolver`] times the QCQP solve
//! inside it, reported as the `solver` workload.

use super::{StepReport, SubCount, Workload};
use crate::counter::TickCounter;
use crate::nominal::PaperNominal;
use crate::real::{to_real, Real};
use core::mem::MaybeUninit;
use core::ptr::addr_of_mut;
use hmpc_core::mpc::condense::HorizonQcqp;
use hmpc_core::mpc::controller::StepSource;
use hmpc_core::mpc::scorpio::{self, np10, ScorpioMpc10};
use hmpc_core::mpc::solver::{HorizonSolver, SolveSummary};
use hmpc_core::qcqp::DataError;
use hmpc_core::scalar::Scalar;
use hmpc_core::task::{LinearTrajectory, TaskSet};
use nalgebra::SVector;

mod recorded {
    include!("../../data/mpc_states.rs");
}

use hmpc_core::mpc::scorpio::np10::{K, NA, NP, NQ, NX};
/// Control steps of the run.
const STEPS: usize = scorpio::SAMPLES;
// The shipped table covers every stage a run reads.
const _: () = assert!(crate::nominal::STAGES.len() > STEPS + NP);

/// The recorded states in [`Real`], converted at compile time (in f32 this halves their flash).
static RECORDED_STATES: [[Real; NX]; recorded::STATES.len()] = to_real(&recorded::STATES);

/// The MPC's solver settings (active-set method first, the interior point as its fallback);
/// with the feature `interior-point-only`, the interior point alone.
fn solver_settings() -> hmpc_core::qcqp::Settings<Real> {
    let settings = scorpio::solver_settings();
    if cfg!(feature = "interior-point-only") {
        settings.with_active_set(false)
    } else {
        settings
    }
}

/// Wraps a solver and counts the ticks of its last solve.
pub struct TimedSolver<S> {
    inner: S,
    counter: Option<&'static TickCounter>,
    last_ticks: u64,
    last: Option<SolveSummary<Real>>,
}

impl<
        S,
        const NZ: usize,
        const NEQ: usize,
        const NG: usize,
        const NH: usize,
        const NRH: usize,
        const NQL: usize,
    > HorizonSolver<Real, NZ, NEQ, NG, NH, NRH, NQL> for TimedSolver<S>
where
    S: HorizonSolver<Real, NZ, NEQ, NG, NH, NRH, NQL>,
{
    fn solve(
        &mut self,
        problem: &mut HorizonQcqp<Real, NZ, NEQ, NG, NH, NRH, NQL>,
        warm_start: &SVector<Real, NZ>,
        solution: &mut SVector<Real, NZ>,
    ) -> Result<SolveSummary<Real>, DataError> {
        let start = self.counter.map(|c| c.now());
        let result = self.inner.solve(problem, warm_start, solution);
        if let (Some(counter), Some(start)) = (self.counter, start) {
            self.last_ticks = counter.now().wrapping_sub(start);
        }
        self.last = result.ok();
        result
    }
}

/// Workspaces of the MPC workload.
pub struct MpcRun {
    tasks: Option<TaskSet<Real, K>>,
    trajectory: LinearTrajectory<Real, K>,
    mpc: ScorpioMpc10<Real>,
    solver: TimedSolver<np10::StackSolver<Real>>,
    state: SVector<Real, NX>,
    torque: [Real; NA],
}

impl MpcRun {
    /// Builds the paper's MPC (default solver settings) in `slot`, field by field (the
    /// controller with `Mpc::init_in`), so that the workspaces never pass through the stack.
    #[inline(never)]
    pub fn init(
        slot: &'static mut MaybeUninit<Self>,
        counter: &'static TickCounter,
    ) -> &'static mut Self {
        let tasks = crate::scenario::mpc_tasks().ok();
        let p = slot.as_mut_ptr();
        // SAFETY: every field is written exactly once below before the reference is formed,
        // and `slot` is exclusively borrowed for 'static.
        unsafe {
            // Without the paper's tasks the controller gets none and every step fails.
            ScorpioMpc10::init_in(
                &mut *addr_of_mut!((*p).mpc).cast::<MaybeUninit<ScorpioMpc10<Real>>>(),
                crate::scenario::mpc_settings(),
                tasks.clone().unwrap_or_default(),
            );
            addr_of_mut!((*p).tasks).write(tasks);
            addr_of_mut!((*p).trajectory).write(scorpio::paper_trajectory());
            addr_of_mut!((*p).solver).write(TimedSolver {
                inner: np10::StackSolver::new(solver_settings()),
                counter: Some(counter),
                last_ticks: 0,
                last: None,
            });
            addr_of_mut!((*p).state).write(SVector::zeros());
            addr_of_mut!((*p).torque).write([0.0; NA]);
            &mut *p
        }
    }

    /// Where the states come from, for the report: the host's closed-loop run of the paper's
    /// controller when the firmware runs that controller, else the nominal's states.
    pub fn state_source() -> &'static str {
        if Self::recording_applies() {
            recorded::SOURCE
        } else {
            "nominal"
        }
    }
}

/// The MPC's preparation phase before the first sample (`Mpc::prepare`: every stage of the
/// first horizon linearised and the QCQP's matrices condensed, from the nominal alone), timed
/// on its own: the first plan then costs what a re-plan costs.
pub struct MpcPrepare<'a>(pub &'a mut MpcRun);

impl Workload for MpcPrepare<'_> {
    const NAME: &'static str = "mpc_prepare";

    fn steps(&self) -> usize {
        1
    }

    fn step(&mut self, _k: usize) -> StepReport {
        let run = &mut *self.0;
        let Some(tasks) = &run.tasks else {
            return StepReport::failed("bad_tasks");
        };
        let table = PaperNominal {
            tasks,
            trajectory: &run.trajectory,
            dt: Real::from_f64(scorpio::DT),
        };
        match run.mpc.prepare(&scorpio::MODEL, &table, 0) {
            Ok(()) => StepReport {
                status: "prepared",
                iterations: 0,
                ok: true,
            },
            Err(_) => StepReport::failed("mpc_error"),
        }
    }
}

impl MpcRun {
    /// The shipped recording is of the paper's controller: it applies to no other.
    fn recording_applies() -> bool {
        crate::scenario::PAPER_CONTROLLER && recorded::STATES.len() >= STEPS
    }
}

impl Workload for MpcRun {
    const NAME: &'static str = "mpc";
    const SUB_NAME: &'static str = "solver";

    fn steps(&self) -> usize {
        STEPS
    }

    fn prepare(&mut self, k: usize) -> bool {
        if let Some(x) = RECORDED_STATES.get(k).filter(|_| Self::recording_applies()) {
            for (s, v) in self.state.iter_mut().zip(x.iter()) {
                *s = *v;
            }
            return true;
        }
        let Some((q, qd)) = crate::nominal::state(k) else {
            return false;
        };
        for j in 0..NQ {
            self.state[j] = q[j];
            self.state[NQ + j] = qd[j];
        }
        true
    }

    fn step(&mut self, k: usize) -> StepReport {
        let Some(tasks) = &self.tasks else {
            return StepReport::failed("bad_tasks");
        };
        let mpc = &mut self.mpc;
        let table = PaperNominal {
            tasks,
            trajectory: &self.trajectory,
            dt: Real::from_f64(scorpio::DT),
        };
        self.solver.last = None;
        match mpc.step(&scorpio::MODEL, &table, &mut self.solver, k, &self.state) {
            Ok(out) => {
                for (t, v) in self.torque.iter_mut().zip(out.torque.iter()) {
                    *t = *v;
                }
                let (status, iterations) = match (out.solve, out.source) {
                    (Some(summary), _) => (summary.status.name(), summary.iterations as u32),
                    (None, StepSource::Fallback) => ("fallback", 0),
                    (None, _) => ("planned", 0),
                };
                StepReport {
                    status,
                    iterations,
                    ok: out.source != StepSource::Fallback,
                }
            }
            Err(_) => StepReport::failed("mpc_error"),
        }
    }

    fn sub_count(&self) -> Option<SubCount> {
        let summary = self.solver.last?;
        Some(SubCount {
            ticks: self.solver.last_ticks,
            status: summary.status.name(),
            iterations: summary.iterations as u32,
            ok: summary.status == hmpc_core::qcqp::Status::Solved,
        })
    }

    fn outputs(&self) -> &[Real] {
        &self.torque
    }
}

//! The paper's MPC closing the loop on a Cortex-M4F: an RTIC 2 application a motor-controller
//! developer can start from (see README.md, "The control loop").
//!
//! - `control` (TIMER0 every 10 ms, priority 2): reads the measured state (a frame from the
//!   UART), runs [`ControlTask::period`] (the plan in force, the WBC where none covers the
//!   sample, the safety layer), sends the torque, and every `N_e` periods hands the sample to
//!   the re-plan;
//! - `replan` (software task, priority 1, preempted by `control`): Algorithm 1's re-plan from
//!   the state predicted `N_e` periods ahead ([`plan_ahead`]); hands the plan over under a
//!   lock, whole;
//! - `idle`: counts the instructions left over in each period (the margin).
//!
//! Processor-in-the-loop under QEMU: the plant (`hmpc pil`) sends the state frame of every
//! period and waits for the command. Its wait is not the MCU's: the control task pauses both
//! timers (period and clock) while it exchanges frames, so MCU time — QEMU's instruction count
//! at the modelled CPU speed — is the controller's own work. Statics only, no heap, f32.
#![no_std]
#![no_main]

use board::cmsdk::{Timer, Uart};
use core::mem::MaybeUninit;
use core::sync::atomic::{AtomicU32, Ordering};
use hmpc_core::link::{
    encode, CommandMsg, CommandSource, Decoder, Frame, Kind, LinkError, ReportMsg, Sequence,
    StateMsg, MAX_FRAME, MAX_PAYLOAD,
};
use hmpc_core::mpc::controller::StepSource;
use hmpc_core::mpc::realtime::{plan_ahead, ControlTask, TorquePlan};
use hmpc_core::mpc::scorpio::{self, np10};
use hmpc_core::task::{LinearTrajectory, TaskSet};
use nalgebra::SVector;
use panic_halt as _;

// `hmpc pil` compares this firmware with the host's run of the paper's controller: built for
// another scenario file (`HMPC_SCENARIO`, the benchmark binary's), it would not be that one.
#[allow(dead_code)]
mod built_for {
    use hmpc_core::mpc::condense::HierarchyMode;
    use hmpc_core::real::{lit, Real};
    include!(concat!(env!("OUT_DIR"), "/scenario.rs"));
}
const _: () = assert!(
    built_for::PAPER_CONTROLLER,
    "the control loop runs the paper's controller: build it without HMPC_SCENARIO"
);

#[cfg(all(feature = "rtt", not(feature = "qemu")))]
use defmt_rtt as _;

// Shared with the benchmark binary (src/main.rs), which uses the rest of them.
#[allow(dead_code)]
#[path = "../nominal.rs"]
mod nominal;
#[allow(dead_code)]
#[path = "../real.rs"]
mod real;

use nominal::PaperNominal;
use real::Real;

type Mpc = np10::Mpc<Real>;
type Solver = np10::StackSolver<Real>;
type Control = ControlTask<
    Real,
    { np10::NQ },
    { np10::NA },
    { np10::NC },
    { np10::NX },
    { np10::NU },
    { np10::NT },
    { np10::K },
    { np10::NP },
>;
type Plan = TorquePlan<Real, { np10::NA }, { np10::NP }>;
type State = SVector<Real, { np10::NX }>;

/// Timer ticks (25 MHz) per 10 ms control period.
const PERIOD_TICKS: u32 = 250_000;
/// Polls of the UART before a frame counts as missing (about 0.1 s of emulated polling; the
/// clocks are paused meanwhile, so this bounds the wait, not MCU time).
const RECEIVE_POLLS: u32 = 20_000_000;
/// A gap in the idle loop's clock readings longer than this (ticks) was a preemption.
const IDLE_GAP_TICKS: u32 = 64;

/// Clock ticks spent in the control task (the re-plan subtracts them from its own span).
static CONTROL_TICKS: AtomicU32 = AtomicU32::new(0);
/// Clock ticks the idle loop saw pass (preemptions excluded).
static IDLE_TICKS: AtomicU32 = AtomicU32::new(0);
/// Instructions per 1000 clock ticks, measured at start-up (a tick is not a whole number of
/// instructions at every modelled CPU speed: 1.25 at 31.25 M instructions/s).
static UNITS_PER_KILOTICK: AtomicU32 = AtomicU32::new(0);

fn clock() -> u32 {
    // SAFETY: read-only access to TIMER1's counter, which only this clock uses.
    unsafe { Timer::timer1() }.elapsed()
}

/// Pauses (true) or resumes both timers: the frame exchange is outside MCU time.
fn pause_clocks(pause: bool) {
    // SAFETY: the control task (priority 2, the highest) is the only caller besides `init`;
    // it pauses and resumes, and `clock` only reads.
    let (mut period, mut clock) = unsafe { (Timer::timer0(), Timer::timer1()) };
    if pause {
        period.pause();
        clock.pause();
    } else {
        clock.resume();
        period.resume();
    }
}

fn units(ticks: u32) -> u32 {
    let per_kilotick = u64::from(UNITS_PER_KILOTICK.load(Ordering::Relaxed));
    (u64::from(ticks) * per_kilotick / 1000).min(u64::from(u32::MAX)) as u32
}

/// Executes exactly `2 * iterations` instructions (`subs` + `bne`).
#[inline(always)]
fn spin(iterations: u32) {
    // SAFETY: a register-only loop.
    unsafe {
        core::arch::asm!(
            "2:", "subs {n}, {n}, #1", "bne 2b",
            n = inout(reg) iterations.max(1) => _,
            options(nomem, nostack),
        );
    }
}

/// Instructions per 1000 clock ticks from two loops of known length (5000 under QEMU
/// `-icount shift=3`: 8 ns per instruction, 40 ns per 25 MHz tick).
fn calibrate() -> u32 {
    let time = |n| {
        let t0 = clock();
        spin(n);
        clock().wrapping_sub(t0)
    };
    let ticks = u64::from(time(1_100_000).saturating_sub(time(100_000)).max(1));
    ((2_000_000_000 + ticks / 2) / ticks) as u32
}

/// The UART link: frames in and out, sequence numbers, error count.
pub struct Link {
    uart: Uart,
    decoder: Decoder,
    received: Sequence,
    sent: u16,
    errors: u32,
}

impl Link {
    /// Waits for the next frame: the first whole one, or the first bad one (garbage before a
    /// sync is counted and skipped), or a timeout; an out-of-order one is refused.
    fn receive(&mut self) -> Result<Frame, LinkError> {
        let mut polls = 0u32;
        while polls < RECEIVE_POLLS {
            polls += 1;
            let Some(byte) = self.uart.try_read() else {
                continue;
            };
            match self.decoder.push(byte) {
                None => {}
                Some(Err(LinkError::Garbage)) => self.errors += 1,
                Some(Err(e)) => {
                    self.errors += 1;
                    self.received.lost();
                    return Err(e);
                }
                Some(Ok(frame)) => {
                    if let Err(e) = self.received.accept(frame.seq) {
                        self.received.resync(frame.seq);
                        self.errors += 1;
                        return Err(e);
                    }
                    return Ok(frame);
                }
            }
        }
        self.decoder.reset();
        self.received.lost();
        self.errors += 1;
        Err(LinkError::Timeout)
    }

    fn send(&mut self, kind: Kind, payload: &[u8]) {
        let mut frame = [0u8; MAX_FRAME];
        if let Some(n) = encode(kind, self.sent, payload, &mut frame) {
            self.uart.write_all(&frame[..n]);
        }
        self.sent = self.sent.wrapping_add(1);
    }
}

/// A re-plan's result and its cost.
#[derive(Clone, Copy)]
pub struct Handover {
    plan: Plan,
    ticks: u32,
}

/// What the control task hands the re-plan.
pub struct Request {
    /// The sample the state is of.
    index: usize,
    /// The sample the plan takes effect at (`ControlTask`'s choice).
    start: usize,
    state: State,
}

/// The re-plan's own state (its task owns it).
pub struct Replanner {
    mpc: &'static mut Mpc,
    solver: &'static mut Solver,
    tasks: TaskSet<Real, { np10::K }>,
    trajectory: LinearTrajectory<Real, { np10::K }>,
}

impl Replanner {
    /// The preparation of the plan at sample 0, before its state is known
    /// (`Mpc::prepare`). A failure is not lost: the first plan then linearises every stage
    /// itself and reports the same error as a failed plan.
    fn prepare_first(&mut self) {
        let table = table(&self.tasks, &self.trajectory);
        let _ = self.mpc.prepare(&scorpio::MODEL, &table, 0);
    }

    fn plan(&mut self, index: usize, state: &State, lead: usize) -> Plan {
        let table = table(&self.tasks, &self.trajectory);
        let (_, plan) = plan_ahead(
            self.mpc,
            &scorpio::MODEL,
            &table,
            self.solver,
            index,
            state,
            lead,
        );
        plan
    }
}

fn table<'a>(
    tasks: &'a TaskSet<Real, { np10::K }>,
    trajectory: &'a LinearTrajectory<Real, { np10::K }>,
) -> PaperNominal<'a> {
    PaperNominal {
        tasks,
        trajectory,
        dt: scorpio::DT as Real,
    }
}

/// The control task's own state.
pub struct Controller {
    control: &'static mut Control,
    link: Link,
    tasks: TaskSet<Real, { np10::K }>,
    trajectory: LinearTrajectory<Real, { np10::K }>,
    index: usize,
    first_state: Option<State>,
    faulted: bool,
    timeouts: u32,
    last_tick: u32,
    last_idle: u32,
    report: ReportMsg,
}

fn source_of(source: StepSource) -> CommandSource {
    match source {
        StepSource::Replanned => CommandSource::Replanned,
        StepSource::Planned => CommandSource::Planned,
        StepSource::Fallback => CommandSource::Fallback,
        StepSource::Rejected(_) => CommandSource::Rejected,
    }
}

/// Ends the run: QEMU exits (0 on success), a board halts at a breakpoint.
fn finish(ok: bool) -> ! {
    #[cfg(feature = "qemu")]
    {
        use cortex_m_semihosting::debug;
        debug::exit(if ok {
            debug::EXIT_SUCCESS
        } else {
            debug::EXIT_FAILURE
        });
    }
    #[cfg(not(feature = "qemu"))]
    {
        let _ = ok;
        cortex_m::asm::bkpt();
    }
    loop {
        cortex_m::asm::wfi();
    }
}

#[rtic::app(device = board::an386, dispatchers = [UART2RX, UART2TX], peripherals = false)]
mod app {
    use super::*;

    #[shared]
    struct Shared {
        /// A finished re-plan waiting for the control task.
        handover: Option<Handover>,
    }

    #[local]
    struct Local {
        controller: Controller,
        replanner: Replanner,
    }

    #[init(local = [
        mpc: MaybeUninit<Mpc> = MaybeUninit::uninit(),
        solver: MaybeUninit<Solver> = MaybeUninit::uninit(),
        control: MaybeUninit<Control> = MaybeUninit::uninit(),
    ])]
    fn init(cx: init::Context) -> (Shared, Local) {
        // SAFETY: init runs once, before any task; these are the only handles.
        let (mut uart, mut clock_timer, mut period) =
            unsafe { (Uart::uart0(), Timer::timer1(), Timer::timer0()) };
        uart.enable(115_200);
        clock_timer.start(u32::MAX, false);
        UNITS_PER_KILOTICK.store(calibrate(), Ordering::Relaxed);
        let settings = scorpio::paper_settings::<Real, { np10::NA }>();
        let tasks = scorpio::paper_tasks::<Real>().unwrap_or_default();
        let trajectory = scorpio::paper_trajectory::<Real>();
        let mpc = Mpc::init_in(cx.local.mpc, settings, tasks.clone());
        let solver = cx
            .local
            .solver
            .write(Solver::new(scorpio::solver_settings()));
        let control = cx
            .local
            .control
            .write(Control::new(settings, tasks.clone()));
        let mut link = Link {
            uart,
            decoder: Decoder::new(),
            received: Sequence::default(),
            sent: 0,
            errors: 0,
        };
        let mut replanner = Replanner {
            mpc,
            solver,
            tasks: tasks.clone(),
            trajectory,
        };
        // Set-up before the loop starts (the robot at rest): the preparation of the first plan
        // (its stages and matrices, from the nominal alone), the first state, then the first
        // plan from it, in force at once.
        let mut report = ReportMsg {
            period_budget: units(PERIOD_TICKS),
            ..ReportMsg::default()
        };
        let t0 = clock();
        replanner.prepare_first();
        report.prepare_count = units(clock().wrapping_sub(t0));
        let mut first_state = None;
        let mut handover = None;
        for _ in 0..4 {
            // The plant's first frame arrives when it does: outside MCU time.
            clock_timer.pause();
            let received = link.receive();
            clock_timer.resume();
            match received {
                Ok(frame) if frame.kind == Kind::State => {
                    if let Ok(msg) = StateMsg::<{ np10::NX }>::read(frame.payload()) {
                        let x = State::from_fn(|j, _| msg.state[j]);
                        let t0 = clock();
                        let plan = replanner.plan(0, &x, 0);
                        let ticks = clock().wrapping_sub(t0);
                        report.first_plan_count = units(ticks);
                        handover = Some(Handover { plan, ticks: 0 });
                        first_state = Some(x);
                        break;
                    }
                }
                _ => {}
            }
        }
        if first_state.is_none() {
            finish(false);
        }
        period.start(PERIOD_TICKS - 1, true);
        // Period 0 at once, with the state already in hand.
        rtic::pend(board::an386::Interrupt::TIMER0);
        let controller = Controller {
            control,
            link,
            tasks,
            trajectory,
            index: 0,
            first_state,
            faulted: false,
            timeouts: 0,
            last_tick: clock(),
            last_idle: 0,
            report,
        };
        (
            Shared { handover },
            Local {
                controller,
                replanner,
            },
        )
    }

    #[idle]
    fn idle(_: idle::Context) -> ! {
        // Adds up the clock's small steps; a long gap was a task preempting idle.
        let mut last = clock();
        loop {
            let now = clock();
            let step = now.wrapping_sub(last);
            if step < IDLE_GAP_TICKS {
                IDLE_TICKS.fetch_add(step, Ordering::Relaxed);
            }
            last = now;
        }
    }

    #[task(binds = TIMER0, priority = 2, shared = [handover], local = [controller])]
    fn control(mut cx: control::Context) {
        let c = &mut *cx.local.controller;
        // SAFETY: TIMER0 is this task's interrupt; clearing it is this task's job.
        unsafe { Timer::timer0() }.clear_interrupt();
        let entered = clock();
        // The previous period's busy share: its ticks less idle's.
        let idle = IDLE_TICKS.load(Ordering::Relaxed);
        let busy = entered
            .wrapping_sub(c.last_tick)
            .saturating_sub(idle.wrapping_sub(c.last_idle));
        c.last_tick = entered;
        c.last_idle = idle;

        pause_clocks(true);
        let sample = match c.first_state.take() {
            Some(x) => Ok(x),
            None => read_state(c),
        };
        pause_clocks(false);

        let start = clock();
        let handed = cx.shared.handover.lock(|h| h.take());
        let replan_ticks = handed.map_or(0, |h| h.ticks);
        let table = table(&c.tasks, &c.trajectory);
        let x = sample.as_ref().ok();
        let (torque, source) = if c.faulted {
            (c.control.safe_output(), CommandSource::Fault)
        } else {
            match c
                .control
                .period(&scorpio::MODEL, &table, c.index, x, handed.map(|h| h.plan))
            {
                Ok(out) => {
                    if let (true, Some(x)) = (out.replan, x) {
                        let request = Request {
                            index: c.index,
                            start: out.replan_start,
                            state: *x,
                        };
                        // The re-plan task may have handed its plan over and not yet returned
                        // (this task preempted it at the end of its lock): ask again next period.
                        if replan::spawn(request).is_err() {
                            c.control.replan_not_started();
                        }
                    }
                    let source = if sample.is_err() {
                        CommandSource::LinkFault
                    } else {
                        source_of(out.source)
                    };
                    (out.torque, source)
                }
                Err(_) => {
                    c.faulted = true;
                    (c.control.safe_output(), CommandSource::Fault)
                }
            }
        };
        let control_ticks = clock().wrapping_sub(start);
        CONTROL_TICKS.fetch_add(clock().wrapping_sub(entered), Ordering::Relaxed);

        let counters = c.control.counters;
        let msg = CommandMsg::<{ np10::NA }> {
            index: c.index as u32,
            source,
            torque: core::array::from_fn(|j| torque[j]),
            control_count: units(control_ticks),
            replan_count: units(replan_ticks),
            busy_count: if c.index == 0 { 0 } else { units(busy) },
            deadline_misses: counters.deadline_misses.min(u32::from(u16::MAX)) as u16,
            protocol_errors: c.link.errors.min(u32::from(u16::MAX)) as u16,
        };
        let mut payload = [0u8; MAX_PAYLOAD];
        pause_clocks(true);
        if let Some(n) = msg.write(&mut payload) {
            c.link.send(Kind::Command, &payload[..n]);
        }
        pause_clocks(false);
        c.index += 1;
    }

    #[task(priority = 1, shared = [handover], local = [replanner])]
    async fn replan(mut cx: replan::Context, request: Request) {
        // Clock and control time read together (no preemption between them).
        let read =
            || cortex_m::interrupt::free(|_| (clock(), CONTROL_TICKS.load(Ordering::Relaxed)));
        let (start, control_before) = read();
        let lead = request.start.saturating_sub(request.index);
        let plan = cx.local.replanner.plan(request.index, &request.state, lead);
        let (end, control_after) = read();
        let span = end.wrapping_sub(start);
        let preempted = control_after.wrapping_sub(control_before);
        let ticks = span.saturating_sub(preempted);
        cx.shared
            .handover
            .lock(|h| *h = Some(Handover { plan, ticks }));
    }
}

/// Consecutive receive timeouts after which the plant is taken to be gone (QEMU: the run
/// ends with a failure; a board would keep sending the safe output).
const GONE_AFTER_TIMEOUTS: u32 = 5;

/// The state frame of period `c.index`: a frame of an earlier period (the plant was slower than
/// the receive timeout and its frame came after that period was answered) is counted and
/// skipped, so one late frame costs one period, not every period after it.
fn read_state(c: &mut Controller) -> Result<State, LinkError> {
    loop {
        let frame = match c.link.receive() {
            Ok(frame) => frame,
            Err(e) => {
                if e == LinkError::Timeout {
                    c.timeouts += 1;
                    if cfg!(feature = "qemu") && c.timeouts >= GONE_AFTER_TIMEOUTS {
                        finish(false);
                    }
                }
                return Err(e);
            }
        };
        c.timeouts = 0;
        match frame.kind {
            Kind::End => end_of_run(c),
            Kind::State => {}
            _ => {
                c.link.errors += 1;
                return Err(LinkError::Kind);
            }
        }
        match StateMsg::<{ np10::NX }>::read(frame.payload()) {
            Ok(msg) if msg.index as usize == c.index => {
                return Ok(State::from_fn(|j, _| msg.state[j]));
            }
            Ok(msg) if (msg.index as usize) < c.index => c.link.errors += 1,
            _ => {
                c.link.errors += 1;
                return Err(LinkError::Payload);
            }
        }
    }
}

/// The plant ended the run: send the totals and stop.
fn end_of_run(c: &mut Controller) -> ! {
    let counters = c.control.counters;
    let mut report = c.report;
    report.control_periods = c.index as u32;
    report.deadline_misses = counters.deadline_misses;
    report.fallback_steps = counters.fallback_steps;
    report.protocol_errors = c.link.errors;
    report.rejected_samples = c.control.safety_counters().rejected_samples;
    report.plans_failed = counters.plans_failed;
    let mut payload = [0u8; MAX_PAYLOAD];
    if let Some(n) = report.write(&mut payload) {
        c.link.send(Kind::Report, &payload[..n]);
    }
    finish(true)
}

//! hmpc on a Cortex-M4F: runs the controller's workloads, timing every step, and reports
//! size-independent numbers (instruction counts, peak stack, statuses). See README.md.
//!
//! Under QEMU (`--features qemu`) the report goes to semihosting and the exit code says
//! pass/fail; on a board it goes to defmt over RTT.
#![no_std]
#![no_main]

mod counter;
mod nominal;
mod real;
mod report;
mod scenario;
mod stack;
mod workloads;

// The board's interrupt vector table (cortex-m-rt's `device` feature needs it linked in).
use board as _;
use cortex_m_rt::entry;
use panic_halt as _;
use report::{finish, out};

#[cfg(all(feature = "rtt", not(feature = "qemu")))]
use defmt_rtt as _;

#[cfg(not(any(feature = "rtt", feature = "qemu")))]
compile_error!("enable `rtt` (a real board, the default) or `qemu` (semihosting under QEMU)");

/// Runs a workload placed in a `static` by `cortex_m::singleton!` (`None`: already taken).
fn run_in_static<W: workloads::Workload>(
    workload: Option<&'static mut W>,
    counter: &counter::TickCounter,
    calibration: &counter::Calibration,
) -> bool {
    match workload {
        Some(workload) => workloads::run(workload, counter, calibration) == 0,
        None => {
            out!("HMPC error=workspace_taken workload={}", W::NAME);
            false
        }
    }
}

#[cfg(feature = "mpc")]
/// The MPC workload: builds the controller in a `static`, then runs it.
fn run_mpc(counter: &'static counter::TickCounter, calibration: &counter::Calibration) -> bool {
    use workloads::mpc::MpcRun;
    let Some(slot) =
        cortex_m::singleton!(: core::mem::MaybeUninit<MpcRun> = core::mem::MaybeUninit::uninit())
    else {
        return false;
    };
    stack::repaint();
    let mpc = MpcRun::init(slot, counter);
    let init_stack = stack::phase_peak_bytes();
    out!(
        "HMPC mpc_setup enabled=1 states={} init_stack_bytes={} scenario={} hierarchy={}",
        MpcRun::state_source(),
        init_stack,
        scenario::NAME,
        scenario::hierarchy_name(),
    );
    // Before the first sample, from the nominal alone: the first plan's stages and matrices.
    let prepared = workloads::run(&mut workloads::mpc::MpcPrepare(mpc), counter, calibration) == 0;
    prepared & (workloads::run(mpc, counter, calibration) == 0)
}

#[entry]
fn main() -> ! {
    let Some(peripherals) = cortex_m::Peripherals::take() else {
        finish(false)
    };
    let Some(counter) = cortex_m::singleton!(: counter::TickCounter = counter::TickCounter::start(peripherals.SYST))
    else {
        finish(false)
    };
    let counter: &'static counter::TickCounter = counter;
    let calibration = counter::calibrate(counter);
    out!(
        "HMPC calibration reference_instructions={} reference_ticks={} units_per_tick={} consistent={} unit={} real={}",
        calibration.reference_instructions,
        calibration.reference_ticks,
        calibration.units_per_tick,
        calibration.consistent as u32,
        counter::UNIT,
        real::REAL_NAME
    );
    let mut pass = calibration.consistent;

    // Workloads, cheapest first. Each `run` prints its steps and summary.
    let failed = workloads::run(
        &mut workloads::counter_check::CounterCheck,
        counter,
        &calibration,
    );
    pass &= failed == 0;
    pass &= run_in_static(
        cortex_m::singleton!(: workloads::model::ModelTerms = workloads::model::ModelTerms::new()),
        counter,
        &calibration,
    );

    pass &= run_in_static(
        cortex_m::singleton!(: workloads::wbc::WbcRun = workloads::wbc::WbcRun::new()),
        counter,
        &calibration,
    );

    #[cfg(feature = "mpc")]
    {
        pass &= run_mpc(counter, &calibration);
    }
    #[cfg(not(feature = "mpc"))]
    out!("HMPC mpc_setup enabled=0");

    out!(
        "HMPC stack peak_bytes={} region_bytes={}",
        stack::peak_bytes(),
        stack::region_bytes()
    );
    finish(pass)
}

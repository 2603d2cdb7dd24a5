//! hmpc on a Cortex-M4F: runs the controller's workloads, timing every step, and reports
//! size-independent numbers (instruction counts, peak stack, statuses). See README.md.
//!
//! Under QEMU (`--features qemu`) the report goes to semihosting and the exit code says
//! pass/fail; on a board it goes to defmt over RTT.
#![no_std]
#![no_main]

mod counter;
mod real;
mod report;
mod scenario;
mod stack;
mod workloads;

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

#[entry]
fn main() -> ! {
    let Some(peripherals) = cortex_m::Peripherals::take() else {
        finish(false)
    };
    let counter = counter::TickCounter::start(peripherals.SYST);
    let calibration = counter::calibrate(&counter);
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
        &counter,
        &calibration,
    );
    pass &= failed == 0;
    pass &= run_in_static(
        cortex_m::singleton!(: workloads::model::ModelTerms = workloads::model::ModelTerms::new()),
        &counter,
        &calibration,
    );

    pass &= run_in_static(
        cortex_m::singleton!(: workloads::wbc::WbcRun = workloads::wbc::WbcRun::new()),
        &counter,
        &calibration,
    );

    out!(
        "HMPC stack peak_bytes={} region_bytes={}",
        stack::peak_bytes(),
        stack::region_bytes()
    );
    finish(pass)
}

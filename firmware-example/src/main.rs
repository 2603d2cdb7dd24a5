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
use core::mem::{ManuallyDrop, MaybeUninit};
use cortex_m_rt::entry;
use panic_halt as _;
use report::{finish, out};

#[cfg(all(feature = "rtt", not(feature = "qemu")))]
use defmt_rtt as _;

#[cfg(not(any(feature = "rtt", feature = "qemu")))]
compile_error!("enable `rtt` (a real board, the default) or `qemu` (semihosting under QEMU)");

/// The workloads' buffers, in one `static`: they run one after the other, so they share it,
/// and static RAM is that of the largest (the MPC's controller, which holds its own WBC for the
/// fallback), as in a firmware that links the controller alone.
union Workspaces {
    model: ManuallyDrop<MaybeUninit<workloads::model::ModelTerms>>,
    wbc: ManuallyDrop<MaybeUninit<workloads::wbc::WbcRun>>,
    #[cfg(feature = "mpc")]
    mpc: ManuallyDrop<MaybeUninit<workloads::mpc::MpcRun>>,
}

/// Writes `new()` into `slot`. Not inlined: the value is built in this function's frame, which
/// is gone before the next workload runs, not in `main`'s, which stays under every workload.
#[inline(never)]
fn init_in<W>(slot: &mut MaybeUninit<W>, new: impl FnOnce() -> W) -> &mut W {
    slot.write(new())
}

#[cfg(feature = "mpc")]
/// The MPC workload: builds the controller in a `static`, then runs it.
fn run_mpc(
    slot: &'static mut MaybeUninit<workloads::mpc::MpcRun>,
    counter: &'static counter::TickCounter,
    calibration: &counter::Calibration,
) -> bool {
    use workloads::mpc::MpcRun;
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
    let Some(workspaces) = cortex_m::singleton!(: Workspaces = Workspaces {
        model: ManuallyDrop::new(MaybeUninit::uninit()),
    }) else {
        finish(false)
    };
    // SAFETY (each field access below): a field of the union is a `MaybeUninit`, valid for any
    // contents, and each workload's borrow ends before the next one writes the union.
    let model = init_in(
        unsafe { &mut workspaces.model },
        workloads::model::ModelTerms::new,
    );
    pass &= workloads::run(model, counter, &calibration) == 0;
    let wbc = init_in(unsafe { &mut workspaces.wbc }, workloads::wbc::WbcRun::new);
    pass &= workloads::run(wbc, counter, &calibration) == 0;

    #[cfg(feature = "mpc")]
    {
        // SAFETY: as above; the MPC is the last workload, so it keeps the union.
        pass &= run_mpc(unsafe { &mut workspaces.mpc }, counter, &calibration);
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

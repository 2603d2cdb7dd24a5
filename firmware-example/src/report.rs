//! Where the report goes: text over semihosting under QEMU (`qemu` feature), defmt over RTT on
//! a real board (default). Every line starts with `HMPC ` and is `key=value` pairs, which
//! `scripts/firmware-report.sh` parses; format strings only use `{}` on integers, floats and
//! `&str`, which both back ends accept.

/// Prints one report line.
#[cfg(feature = "qemu")]
macro_rules! out {
    ($($arg:tt)*) => { cortex_m_semihosting::hprintln!($($arg)*) };
}

/// Prints one report line.
#[cfg(not(feature = "qemu"))]
macro_rules! out {
    ($($arg:tt)*) => { defmt::println!($($arg)*) };
}

pub(crate) use out;

/// Ends the run: under QEMU the emulator exits with code 0 on `pass` and 1 otherwise; on a
/// board a breakpoint stops the probe's runner, then the core sleeps.
pub fn finish(pass: bool) -> ! {
    out!("HMPC result={}", if pass { "pass" } else { "fail" });
    #[cfg(feature = "qemu")]
    {
        use cortex_m_semihosting::debug;
        debug::exit(if pass {
            debug::EXIT_SUCCESS
        } else {
            debug::EXIT_FAILURE
        });
    }
    #[cfg(not(feature = "qemu"))]
    cortex_m::asm::bkpt();
    loop {
        cortex_m::asm::wfi();
    }
}

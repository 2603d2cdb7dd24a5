//! Standard output without `print!`'s panic: a subcommand's report goes through
//! [`crate::outln!`] / [`crate::out!`], which return an error naming stdout when the write fails
//! (a full disk), so the command says so and exits non-zero. A reader that closed the pipe early
//! (`hmpc … | head`) ends the command quietly with status 141, what a Unix filter killed by
//! `SIGPIPE` reports (128 + 13), so a pipeline with `pipefail` sees that the output was cut.

use std::io::Write;

/// The exit status of a command whose reader closed the pipe (`128 + SIGPIPE`).
pub const CLOSED_PIPE: i32 = 141;

/// Writes `args` to stdout (see the module documentation).
pub fn write(args: std::fmt::Arguments<'_>) -> Result<(), String> {
    let mut stdout = std::io::stdout().lock();
    match stdout.write_fmt(args).and_then(|()| stdout.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => std::process::exit(CLOSED_PIPE),
        Err(e) => Err(format!("cannot write to stdout: {e}")),
    }
}

/// `print!` that returns `Result<(), String>` instead of panicking ([`write()`]).
#[macro_export]
macro_rules! out {
    ($($arg:tt)*) => { $crate::cli::output::write(format_args!($($arg)*)) };
}

/// `println!` that returns `Result<(), String>` instead of panicking ([`write()`]).
#[macro_export]
macro_rules! outln {
    () => { $crate::cli::output::write(format_args!("\n")) };
    ($($arg:tt)*) => { $crate::cli::output::write(format_args!("{}\n", format_args!($($arg)*))) };
}

//! Printing that ends quietly when the reader goes away.
//!
//! `ergc debug ast FILE | head` closes the pipe after ten lines; `println!` then panics with
//! "failed printing to stdout: Broken pipe" and a backtrace. Every command prints through the
//! macros of this module instead (clippy's `print_stdout` / `print_stderr` lints keep it so): a
//! write that fails because the reader is gone ends the process at once with status 141
//! (128 + SIGPIPE, what a shell reports for a Unix filter killed by a closed pipe), without a
//! message. The status is non-zero on purpose: a command cut off before its verdict was read is
//! never reported as a clean run (`set -o pipefail` sees it). Any other write error is reported
//! once on stderr (if it is still open) and ends the process with status 1.

use std::fmt;
use std::io::{self, Write};

/// The exit status of a command whose output was closed by its reader (128 + SIGPIPE).
pub const CLOSED_OUTPUT: i32 = 141;

/// Writes `args` to stdout (see the module docs for what happens when it cannot).
pub fn stdout(args: fmt::Arguments) {
    let mut out = io::stdout().lock();
    if let Err(e) = out.write_fmt(args) {
        gone(e, true);
    }
}

/// Writes `args` to stderr (see the module docs for what happens when it cannot).
pub fn stderr(args: fmt::Arguments) {
    let mut err = io::stderr().lock();
    if let Err(e) = err.write_fmt(args) {
        gone(e, false);
    }
}

fn gone(e: io::Error, was_stdout: bool) -> ! {
    if e.kind() == io::ErrorKind::BrokenPipe {
        std::process::exit(CLOSED_OUTPUT);
    }
    if was_stdout {
        // Best effort: stderr may be closed too.
        let _ = writeln!(io::stderr(), "error[E0107]: cannot write to standard output: {e}");
    }
    std::process::exit(1);
}

/// `println!` to stdout through [`stdout`].
macro_rules! outln {
    () => { $crate::cli::print::stdout(format_args!("\n")) };
    ($($arg:tt)*) => { $crate::cli::print::stdout(format_args!("{}\n", format_args!($($arg)*))) };
}

/// `print!` to stdout through [`stdout`].
macro_rules! out {
    ($($arg:tt)*) => { $crate::cli::print::stdout(format_args!($($arg)*)) };
}

/// `eprintln!` to stderr through [`stderr`].
macro_rules! errln {
    () => { $crate::cli::print::stderr(format_args!("\n")) };
    ($($arg:tt)*) => { $crate::cli::print::stderr(format_args!("{}\n", format_args!($($arg)*))) };
}

/// `eprint!` to stderr through [`stderr`].
macro_rules! err {
    ($($arg:tt)*) => { $crate::cli::print::stderr(format_args!($($arg)*)) };
}

//! The `ergc` command line: parses arguments, reads files, prints, draws, sets the exit status.
//! All the computing is in the `ergc` library.

#![deny(unsafe_code)]
// Output goes through cli::print, which ends quietly when the reader closes the pipe.
#![warn(clippy::print_stdout, clippy::print_stderr)]

mod cli;
mod lsp;
mod plot;

fn main() -> std::process::ExitCode {
    cli::run()
}

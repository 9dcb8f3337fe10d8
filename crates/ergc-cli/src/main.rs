//! The `ergc` command line: parses arguments, reads files, prints, draws, sets the exit status.
//! All the computing is in the `ergc` library.

#![deny(unsafe_code)]

mod cli;
mod lsp;
mod plot;

fn main() -> std::process::ExitCode {
    cli::run()
}

//! The `ergc` command line: parses arguments, reads files, prints, sets the exit status.
//! All the work is in the library.

mod cli;

fn main() -> std::process::ExitCode {
    cli::run()
}

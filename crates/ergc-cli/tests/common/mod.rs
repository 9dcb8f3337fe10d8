//! What the integration tests that drive the real `ergc` binary share.
#![allow(dead_code)] // each test crate uses its own subset

use std::process::{Command, Output};

/// Runs `ergc ARGS…` from the crate root, without colour, and waits for it.
pub fn ergc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ergc"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .env("NO_COLOR", "1")
        .output()
        .expect("run ergc")
}

/// The exit status (a test fails if ergc was killed by a signal, e.g. a stack overflow).
pub fn status(o: &Output) -> i32 {
    o.status.code().expect("exited normally, not by a signal")
}

/// Standard output as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Standard error as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

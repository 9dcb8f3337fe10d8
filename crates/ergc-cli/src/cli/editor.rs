//! `ergc fmt` and `ergc lsp`: thin wrappers over [`ergc::fmt`] and [`ergc::lsp`].

use std::io::{Read, Write};
use std::path::Path;
use std::process::ExitCode;

use ergc::diagnostics::{Code, Diagnostic};
use ergc::syntax;

use super::session::{Session, MAX_INPUT_BYTES};

/// `ergc fmt FILE… [--check]`: rewrites each named file in place in the canonical layout (only
/// when it changes), or with `--check` writes nothing and prints a diff of each file that is not
/// formatted. `-` is standard input, formatted to standard output. A file that does not parse is
/// reported (every broken item's E01xx, see [`syntax::parse_recovering`]) and left as it is. Exit status 1 if any file did not parse or could not be written,
/// or (with `--check`) is not formatted.
pub(crate) fn fmt(session: &mut Session, files: &[std::path::PathBuf], check: bool) -> ExitCode {
    let mut unformatted = 0usize;
    for path in files {
        let stdin = path.as_os_str() == "-";
        let (id, bytes) = if stdin {
            let mut bytes = Vec::new();
            if let Err(e) = std::io::stdin().take(MAX_INPUT_BYTES + 1).read_to_end(&mut bytes) {
                session.emit(&[Diagnostic::error(Code::E0105, format!("cannot read standard input: {e}"))]);
                continue;
            }
            if bytes.len() as u64 > MAX_INPUT_BYTES {
                session.emit(&[Diagnostic::error(
                    Code::E0105,
                    format!("standard input is over the {} MiB input limit", MAX_INPUT_BYTES >> 20),
                )]);
                continue;
            }
            (session.files.add("<stdin>", String::from_utf8_lossy(&bytes).into_owned()), bytes)
        } else {
            match session.read(path) {
                Ok(x) => x,
                Err(d) => {
                    session.emit(&[d]);
                    continue;
                }
            }
        };
        let formatted = match syntax::decode(id, &bytes).and_then(|text| ergc::fmt::format(id, text).map(|f| (text, f))) {
            Ok(x) => x,
            Err(e) => {
                // Every broken item's error, as `ergc check` reports them; the file is left as
                // it is (formatting only the items that parse would drop the others).
                let recovered = syntax::decode(id, &bytes).ok().and_then(|text| syntax::parse_recovering(id, text).ok());
                match recovered.filter(|r| !r.broken.is_empty()) {
                    Some(r) => session.emit(&r.broken.iter().map(|b| Diagnostic::from(&b.error)).collect::<Vec<_>>()),
                    None => session.emit(&[Diagnostic::from(&e)]),
                }
                continue;
            }
        };
        let (text, formatted) = formatted;
        if check {
            if formatted != text {
                unformatted += 1;
                let name = if stdin { "<stdin>".to_string() } else { path.display().to_string() };
                out!("Diff in {name}:\n{}", ergc::fmt::diff(text, &formatted));
            }
        } else if stdin {
            out!("{formatted}");
        } else if formatted != text {
            if let Err(e) = write_in_place(path, &formatted) {
                session.emit(&[
                    Diagnostic::error(Code::E0105, format!("cannot write `{}`: {e}", path.display())).note("the file is unchanged")
                ]);
            }
        }
    }
    if check && unformatted > 0 {
        errln!(
            "{unformatted} file{} not formatted; `ergc fmt FILE…` rewrites {}",
            if unformatted == 1 { " is" } else { "s are" },
            if unformatted == 1 { "it" } else { "them" }
        );
    }
    if session.errors > 0 || unformatted > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

/// Replaces the contents of `path` (following a symlink to its target) through a temporary
/// file in the same directory and a rename, keeping the file's permissions: a crash leaves
/// either the old or the new text, never half of one. A file with other hard links is
/// rewritten in place instead (a rename would leave the other names on the old text): the new
/// text is first written to the temporary, so a crash while overwriting leaves it complete
/// there. A file its owner cannot write (no write permission bit for the user, or a
/// read-only attribute) is refused, as an editor would: the rename would otherwise replace it
/// regardless of its permissions.
fn write_in_place(path: &Path, text: &str) -> std::io::Result<()> {
    let target = std::fs::canonicalize(path)?;
    let metadata = std::fs::metadata(&target)?;
    let permissions = metadata.permissions();
    #[cfg(unix)]
    let linked = {
        use std::os::unix::fs::MetadataExt;
        metadata.nlink() > 1
    };
    #[cfg(not(unix))]
    let linked = false;
    #[cfg(unix)]
    let read_only = {
        use std::os::unix::fs::PermissionsExt;
        permissions.mode() & 0o200 == 0
    };
    #[cfg(not(unix))]
    let read_only = permissions.readonly();
    if read_only {
        return Err(std::io::Error::new(std::io::ErrorKind::PermissionDenied, "the file is read-only"));
    }
    let dir = target.parent().unwrap_or(Path::new("."));
    let name = target.file_name().map_or_else(|| "file".into(), |n| n.to_string_lossy().into_owned());
    let tmp = dir.join(format!(".{name}.ergc-fmt-{}", std::process::id()));
    super::interrupt::register(tmp.clone());
    let result = (|| {
        let mut file = std::fs::OpenOptions::new().write(true).create_new(true).open(&tmp)?;
        file.write_all(text.as_bytes())?;
        file.sync_all()?;
        std::fs::set_permissions(&tmp, permissions)?;
        if linked {
            // Every hard link keeps seeing the file: overwrite its inode, then drop the copy.
            let mut original = std::fs::OpenOptions::new().write(true).truncate(true).open(&target)?;
            original.write_all(text.as_bytes())?;
            original.sync_all()?;
            std::fs::remove_file(&tmp)?;
            super::interrupt::forget(&tmp);
            return Ok(());
        }
        let mut renaming = super::interrupt::Renaming::start();
        let renamed = std::fs::rename(&tmp, &target);
        renaming.done(&tmp);
        renamed
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
        super::interrupt::forget(&tmp);
    }
    result
}

/// `ergc lsp`: the language server on standard input and output.
pub(crate) fn lsp() -> ExitCode {
    // The bounded framing of `lsp::transport` (lsp-server's own reader allocates whatever
    // Content-Length says). The reader thread is not joined: it may be blocked on stdin, and
    // it ends with the process.
    let (connection, _reader, writer) = crate::lsp::transport::stdio();
    let result = crate::lsp::run(&connection);
    drop(connection);
    let written = writer.join().unwrap_or_else(|_| Err(std::io::Error::other("the writer thread panicked")));
    match (result, written) {
        (Ok(()), Ok(())) => ExitCode::SUCCESS,
        (Err(e), _) => {
            errln!("error: ergc lsp: {e}");
            ExitCode::from(1)
        }
        (_, Err(e)) => {
            errln!("error: ergc lsp: {e}");
            ExitCode::from(1)
        }
    }
}

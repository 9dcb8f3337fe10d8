//! Writing run outputs safely: only under `--out`, never over an existing file without
//! `--force`, never through a symlink, and all files of a run or none.
//!
//! The directory is resolved once ([`resolve`]): `..` is refused, a trailing slash does not
//! change the path checked, and every existing component must be a real directory — so
//! `--out link/`, `--out link/sub` and `--out x/../../y` are refused like `--out link`. The set
//! is opened ([`OutputSet::open`]) before anything is computed: the directory is created and
//! locked (an advisory `flock` on `.ergc-lock`, so a second run into the same directory is
//! refused while the first holds it), temporary files a killed run left are removed, and every
//! target is checked. [`OutputSet::write`] writes every file to an exclusive temporary
//! (`.NAME.tmp-PID`) first and renames them only when all were written; on a failure the
//! temporaries are removed and no target is touched; a SIGTERM, SIGINT or SIGHUP removes them
//! too, and one that arrives during the renames waits for the last (`interrupt`).

use std::fs::{File, OpenOptions};
use std::io::Write as _;
use std::path::{Component, Path, PathBuf};

use super::interrupt;

/// The lock file of an output directory.
const LOCK: &str = ".ergc-lock";

/// `dir` as it will be opened, once: `.` components dropped, a trailing separator dropped, no
/// `..`, and every component that exists a directory that is not a symlink.
pub fn resolve(dir: &Path) -> Result<PathBuf, String> {
    let mut out = PathBuf::new();
    for c in dir.components() {
        match c {
            Component::ParentDir => return Err(format!("refusing `--out {}`: `..` would leave the directory given", dir.display())),
            Component::CurDir => continue,
            other => out.push(other),
        }
        if let Ok(meta) = std::fs::symlink_metadata(&out) {
            if meta.file_type().is_symlink() {
                return Err(format!("refusing to write through the symlink `{}`", out.display()));
            }
            if !meta.is_dir() {
                return Err(format!("`{}` exists and is not a directory", out.display()));
            }
        }
    }
    if out.as_os_str().is_empty() {
        out.push(".");
    }
    Ok(out)
}

/// Files to write into one directory.
pub struct OutputSet {
    dir: PathBuf,
    files: Vec<(String, Vec<u8>)>,
    /// The directory's lock, held from [`OutputSet::open`] until the set is dropped.
    lock: Option<File>,
}

fn check_name(name: &str) -> Result<(), String> {
    if name.contains('/') || name.contains('\\') || name == ".." || name == "." || name.is_empty() || name == LOCK {
        return Err(format!("refusing to write `{name}` outside the output directory"));
    }
    Ok(())
}

impl OutputSet {
    /// An empty set for `dir`, not opened yet ([`OutputSet::write`] opens it).
    pub fn new(dir: PathBuf) -> Self {
        OutputSet { dir, files: Vec::new(), lock: None }
    }

    /// Opens the set for `dir` before the run, for the files `names` it may write: resolves
    /// `dir`, creates and locks it, removes stale temporaries, and checks each target (not a
    /// symlink; absent unless `force`). Errs with the reason (E0106) when any rule fails.
    pub fn open(dir: &Path, names: &[&str], force: bool) -> Result<Self, String> {
        let mut set = OutputSet::new(dir.to_path_buf());
        set.prepare(names.iter().copied(), force)?;
        Ok(set)
    }

    fn prepare<'a>(&mut self, names: impl Iterator<Item = &'a str> + Clone, force: bool) -> Result<(), String> {
        for name in names.clone() {
            check_name(name)?;
        }
        if self.lock.is_none() {
            let dir = resolve(&self.dir)?;
            std::fs::create_dir_all(&dir).map_err(|e| format!("cannot create `{}`: {e}", dir.display()))?;
            // Resolved again: the directories created must still be real ones.
            let dir = resolve(&dir)?;
            let lock_path = dir.join(LOCK);
            if std::fs::symlink_metadata(&lock_path).is_ok_and(|m| m.file_type().is_symlink()) {
                return Err(format!("refusing to write through the symlink `{}`", lock_path.display()));
            }
            let lock = OpenOptions::new()
                .create(true)
                .truncate(false)
                .write(true)
                .open(&lock_path)
                .map_err(|e| format!("cannot lock `{}`: {e}", dir.display()))?;
            lock.try_lock().map_err(|_| format!("`{}` is being written by another ergc run", dir.display()))?;
            // Holding the lock: any temporary here was left by a run that was killed.
            if let Ok(entries) = std::fs::read_dir(&dir) {
                for entry in entries.flatten() {
                    let name = entry.file_name().to_string_lossy().into_owned();
                    if name.starts_with('.') && name.contains(".tmp-") {
                        let _ = std::fs::remove_file(entry.path());
                    }
                }
            }
            self.dir = dir;
            self.lock = Some(lock);
        }
        for name in names {
            let target = self.dir.join(name);
            if let Ok(meta) = std::fs::symlink_metadata(&target) {
                if meta.file_type().is_symlink() {
                    return Err(format!("refusing to write through the symlink `{}`", target.display()));
                }
                if meta.is_dir() {
                    return Err(format!("`{}` is a directory", target.display()));
                }
                if !force {
                    return Err(format!("`{}` already exists (use --force to overwrite it)", target.display()));
                }
            }
        }
        Ok(())
    }

    /// [`OutputSet::open`] for a command: a refusal is diagnostic E0106 (returns `None`).
    pub(crate) fn open_for(session: &mut super::session::Session, dir: &Path, names: &[&str], force: bool) -> Option<Self> {
        match OutputSet::open(dir, names, force) {
            Ok(set) => Some(set),
            Err(e) => {
                session.emit(&[ergc::diagnostics::Diagnostic::error(ergc::diagnostics::Code::E0106, e)]);
                None
            }
        }
    }

    /// Adds a file `name` (a plain file name, no separators).
    pub fn add(&mut self, name: &str, contents: impl Into<Vec<u8>>) {
        self.files.push((name.to_string(), contents.into()));
    }

    /// [`OutputSet::write`] for a command: a refusal is diagnostic E0106 (returns `false`); the
    /// files written are listed on standard error unless `quiet`.
    pub(crate) fn commit(&mut self, session: &mut super::session::Session, force: bool, quiet: bool) -> bool {
        match self.write(force) {
            Ok(paths) => {
                if !quiet {
                    errln!("wrote {}", paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "));
                }
                true
            }
            Err(e) => {
                session.emit(&[ergc::diagnostics::Diagnostic::error(ergc::diagnostics::Code::E0106, e)]);
                false
            }
        }
    }

    /// Writes every file, or none: opens the set if [`OutputSet::open`] did not, checks all
    /// targets, writes all temporaries, then renames them.
    pub fn write(&mut self, force: bool) -> Result<Vec<PathBuf>, String> {
        let names: Vec<String> = self.files.iter().map(|(n, _)| n.clone()).collect();
        self.prepare(names.iter().map(String::as_str), force)?;
        let mut temps: Vec<PathBuf> = Vec::new();
        let cleanup = |temps: &[PathBuf]| {
            for t in temps {
                let _ = std::fs::remove_file(t);
                interrupt::forget(t);
            }
        };
        for (name, contents) in &self.files {
            let tmp = self.dir.join(format!(".{name}.tmp-{}", std::process::id()));
            // Exclusive: never through a file or symlink that appeared at this name. Registered
            // first, so that a signal from here on removes it (docs in `interrupt`).
            interrupt::register(tmp.clone());
            let written = OpenOptions::new().write(true).create_new(true).open(&tmp).and_then(|mut f| {
                temps.push(tmp.clone());
                f.write_all(contents)?;
                f.sync_all()
            });
            if let Err(e) = written {
                interrupt::forget(&tmp);
                cleanup(&temps);
                return Err(format!("cannot write `{}`: {e} (no file of the run was written)", self.dir.join(name).display()));
            }
        }
        interrupt::test_signal_at("temporaries");
        // A signal from here on waits for the last rename: all files are replaced, or (a
        // rename failed) the remaining temporaries are removed.
        let mut renaming = interrupt::Renaming::start();
        let mut targets = Vec::new();
        for (i, ((name, _), tmp)) in self.files.iter().zip(&temps).enumerate() {
            let target = self.dir.join(name);
            if i == 1 {
                interrupt::test_signal_at("renaming");
            }
            if let Err(e) = std::fs::rename(tmp, &target) {
                for t in &temps[i..] {
                    let _ = std::fs::remove_file(t);
                    renaming.done(t);
                }
                return Err(format!("cannot write `{}`: {e}", target.display()));
            }
            renaming.done(tmp);
            targets.push(target);
        }
        Ok(targets)
    }
}

/// The default output directory of a mission: `runs/<name>/`.
pub fn default_dir(name: &str) -> PathBuf {
    let safe: String = name.chars().map(|c| if c.is_alphanumeric() || c == '_' || c == '-' { c } else { '_' }).collect();
    Path::new("runs").join(if safe.is_empty() { "mission".into() } else { safe })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("ergc-output-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn names_that_leave_the_directory_are_refused() {
        let dir = scratch("names");
        for name in ["../escape.csv", "..", ".", "", "a/b", "a\\b", "/etc/passwd"] {
            let mut set = OutputSet::new(dir.clone());
            set.add(name, "x");
            let e = set.write(true).unwrap_err();
            assert!(e.contains("outside the output directory"), "{name}: {e}");
        }
        assert!(!dir.exists(), "a refused set created its directory");
    }

    #[test]
    fn all_targets_are_checked_before_the_first_write() {
        let dir = scratch("atomic");
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("b.txt"), "old").unwrap();
        let mut set = OutputSet::new(dir.clone());
        set.add("a.txt", "new a");
        set.add("b.txt", "new b");
        assert!(set.write(false).is_err());
        assert!(!dir.join("a.txt").exists(), "wrote a.txt before refusing b.txt");
        assert_eq!(std::fs::read_to_string(dir.join("b.txt")).unwrap(), "old");
        set.write(true).unwrap();
        // A second set into the same directory is refused while the first holds its lock.
        let second = OutputSet::open(&dir, &["c.txt"], true);
        assert!(second.is_err_and(|e| e.contains("another ergc run")));
        drop(set);
        // A temporary left by a killed run is removed when the set is opened.
        std::fs::write(dir.join(".a.txt.tmp-99999"), "partial").unwrap();
        let _third = OutputSet::open(&dir, &["c.txt"], true).unwrap();
        assert!(!dir.join(".a.txt.tmp-99999").exists());
        assert_eq!(std::fs::read_to_string(dir.join("a.txt")).unwrap(), "new a");
        assert_eq!(std::fs::read_to_string(dir.join("b.txt")).unwrap(), "new b");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[cfg(unix)]
    #[test]
    fn the_directory_is_resolved_once() {
        let dir = scratch("resolve");
        std::fs::create_dir_all(dir.join("real")).unwrap();
        std::os::unix::fs::symlink(dir.join("real"), dir.join("link")).unwrap();
        for out in ["link", "link/", "link/sub", "link/./sub/", "real/../link"] {
            let e = resolve(&dir.join(out)).unwrap_err();
            assert!(e.contains("symlink") || e.contains("`..`"), "{out}: {e}");
        }
        assert!(resolve(Path::new("x/../../y")).unwrap_err().contains("`..`"));
        assert_eq!(resolve(&dir.join("real/")).unwrap(), dir.join("real"));
        assert_eq!(resolve(Path::new("./")).unwrap(), Path::new("."));
        // A failed write (a target that is a directory) leaves no temporary and no partial set.
        std::fs::create_dir_all(dir.join("real/b.txt")).unwrap();
        let mut set = OutputSet::new(dir.join("real"));
        set.add("a.txt", "a");
        set.add("b.txt", "b");
        assert!(set.write(true).is_err());
        let left: Vec<_> = std::fs::read_dir(dir.join("real")).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert!(left.iter().all(|n| n == "b.txt" || n == LOCK), "{left:?}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

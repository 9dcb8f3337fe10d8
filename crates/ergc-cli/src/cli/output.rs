//! Writing run outputs safely: only under `--out`, never over an existing file without
//! `--force`, never through a symlink, and all files of a run or none.
//!
//! The directory is resolved once ([`resolve`]): `..` is refused, a trailing slash does not
//! change the path checked, and every existing component must be a real directory — so
//! `--out link/`, `--out link/sub` and `--out x/../../y` are refused like `--out link`. The set
//! is opened ([`OutputSet::open`]) before anything is computed: the directory is created,
//! opened once as a handle ([`DirHandle`], `O_DIRECTORY | O_NOFOLLOW` on Unix), and locked (an
//! advisory `flock` on `.ergc-lock`, so a second run into the same directory is refused while
//! the first holds it); temporary files a killed run left are removed, and every target is
//! checked. From then on every file operation goes through the handle (`openat`, `renameat`,
//! `unlinkat`), so swapping the directory for a symlink after the check cannot redirect the
//! files; and before the renames the path must still name the directory of the handle, or the
//! run is refused (E0106) with nothing written. [`OutputSet::write`] writes every file to an
//! exclusive temporary (`.NAME.tmp-PID`) first and renames them only when all were written; on a
//! failure the temporaries are removed and no target is touched; a SIGTERM, SIGINT or SIGHUP
//! removes them too, and one that arrives during the renames waits for the last (`interrupt`).
//! The lock file is removed when the set is dropped, so a run leaves only the files it wrote.

use std::fs::File;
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

/// What a name in the output directory is, read without following a symlink.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Symlink,
    Directory,
    Other,
}

/// The output directory, opened once: every operation on its entries is relative to it.
#[cfg(unix)]
struct DirHandle {
    fd: std::os::fd::OwnedFd,
}

#[cfg(unix)]
impl DirHandle {
    fn open(path: &Path) -> std::io::Result<DirHandle> {
        use rustix::fs::{Mode, OFlags};
        let fd = rustix::fs::open(path, OFlags::RDONLY | OFlags::DIRECTORY | OFlags::NOFOLLOW | OFlags::CLOEXEC, Mode::empty())?;
        Ok(DirHandle { fd })
    }

    /// `path` (its last component not followed) still names this directory.
    fn is_at(&self, path: &Path) -> bool {
        let (Ok(here), Ok(there)) = (rustix::fs::fstat(&self.fd), rustix::fs::lstat(path)) else {
            return false;
        };
        here.st_dev == there.st_dev && here.st_ino == there.st_ino
    }

    fn kind(&self, name: &str) -> Option<Kind> {
        let st = rustix::fs::statat(&self.fd, name, rustix::fs::AtFlags::SYMLINK_NOFOLLOW).ok()?;
        Some(match rustix::fs::FileType::from_raw_mode(st.st_mode) {
            rustix::fs::FileType::Symlink => Kind::Symlink,
            rustix::fs::FileType::Directory => Kind::Directory,
            _ => Kind::Other,
        })
    }

    /// Opens `name` for writing, never through a symlink; `exclusive`: only if it is new.
    fn create(&self, name: &str, exclusive: bool) -> std::io::Result<File> {
        use rustix::fs::{Mode, OFlags};
        let mut flags = OFlags::WRONLY | OFlags::CREATE | OFlags::NOFOLLOW | OFlags::CLOEXEC;
        if exclusive {
            flags |= OFlags::EXCL;
        }
        let fd = rustix::fs::openat(&self.fd, name, flags, Mode::from_raw_mode(0o644))?;
        Ok(File::from(fd))
    }

    /// `name` is the file `file` is open on.
    fn holds(&self, name: &str, file: &File) -> bool {
        let (Ok(here), Ok(there)) = (rustix::fs::statat(&self.fd, name, rustix::fs::AtFlags::SYMLINK_NOFOLLOW), rustix::fs::fstat(file))
        else {
            return false;
        };
        here.st_dev == there.st_dev && here.st_ino == there.st_ino
    }

    fn rename(&self, from: &str, to: &str) -> std::io::Result<()> {
        Ok(rustix::fs::renameat(&self.fd, from, &self.fd, to)?)
    }

    fn remove(&self, name: &str) -> std::io::Result<()> {
        Ok(rustix::fs::unlinkat(&self.fd, name, rustix::fs::AtFlags::empty())?)
    }

    fn names(&self) -> Vec<String> {
        let Ok(dir) = rustix::fs::Dir::read_from(&self.fd) else { return vec![] };
        dir.filter_map(Result::ok).map(|e| e.file_name().to_string_lossy().into_owned()).collect()
    }
}

/// Where no `openat` exists: the same operations on paths, checked as on Unix but not bound to
/// the directory that was checked.
#[cfg(not(unix))]
struct DirHandle {
    path: PathBuf,
}

#[cfg(not(unix))]
impl DirHandle {
    fn open(path: &Path) -> std::io::Result<DirHandle> {
        Ok(DirHandle { path: path.to_path_buf() })
    }
    fn is_at(&self, path: &Path) -> bool {
        std::fs::symlink_metadata(path).is_ok_and(|m| m.is_dir()) && path == self.path
    }
    fn kind(&self, name: &str) -> Option<Kind> {
        let m = std::fs::symlink_metadata(self.path.join(name)).ok()?;
        Some(if m.file_type().is_symlink() {
            Kind::Symlink
        } else if m.is_dir() {
            Kind::Directory
        } else {
            Kind::Other
        })
    }
    fn create(&self, name: &str, exclusive: bool) -> std::io::Result<File> {
        let mut o = std::fs::OpenOptions::new();
        o.write(true);
        if exclusive {
            o.create_new(true);
        } else {
            o.create(true).truncate(false);
        }
        o.open(self.path.join(name))
    }
    fn holds(&self, name: &str, _file: &File) -> bool {
        self.path.join(name).exists()
    }
    fn rename(&self, from: &str, to: &str) -> std::io::Result<()> {
        std::fs::rename(self.path.join(from), self.path.join(to))
    }
    fn remove(&self, name: &str) -> std::io::Result<()> {
        std::fs::remove_file(self.path.join(name))
    }
    fn names(&self) -> Vec<String> {
        std::fs::read_dir(&self.path)
            .map(|d| d.flatten().map(|e| e.file_name().to_string_lossy().into_owned()).collect())
            .unwrap_or_default()
    }
}

/// The opened, locked directory of an [`OutputSet`].
struct Opened {
    handle: DirHandle,
    lock: File,
}

impl Drop for Opened {
    fn drop(&mut self) {
        // Still holding the lock: remove the lock file if it is ours (a run that opened it and
        // waits for the lock finds, once it has it, that the name no longer holds its file, and
        // opens a new one; see `OutputSet::prepare`).
        if self.handle.holds(LOCK, &self.lock) {
            let _ = self.handle.remove(LOCK);
        }
    }
}

/// Files to write into one directory.
pub struct OutputSet {
    dir: PathBuf,
    files: Vec<(String, Vec<u8>)>,
    /// The directory's handle and lock, held from [`OutputSet::open`] until the set is dropped.
    opened: Option<Opened>,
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
        OutputSet { dir, files: Vec::new(), opened: None }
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
        if self.opened.is_none() {
            let dir = resolve(&self.dir)?;
            std::fs::create_dir_all(&dir).map_err(|e| format!("cannot create `{}`: {e}", dir.display()))?;
            // Resolved again: the directories created must still be real ones.
            let dir = resolve(&dir)?;
            let handle = DirHandle::open(&dir).map_err(|e| format!("cannot open `{}`: {e}", dir.display()))?;
            let lock = lock(&handle, &dir)?;
            let opened = Opened { handle, lock };
            // Holding the lock: any temporary here was left by a run that was killed.
            for name in opened.handle.names() {
                if name.starts_with('.') && name.contains(".tmp-") {
                    let _ = opened.handle.remove(&name);
                }
            }
            self.dir = dir;
            self.opened = Some(opened);
        }
        let handle = &self.opened.as_ref().expect("opened above").handle;
        for name in names {
            let target = self.dir.join(name);
            match handle.kind(name) {
                Some(Kind::Symlink) => return Err(format!("refusing to write through the symlink `{}`", target.display())),
                Some(Kind::Directory) => return Err(format!("`{}` is a directory", target.display())),
                Some(Kind::Other) if !force => return Err(format!("`{}` already exists (use --force to overwrite it)", target.display())),
                _ => {}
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
    /// targets, writes all temporaries, checks that the path still names the directory opened,
    /// then renames them.
    pub fn write(&mut self, force: bool) -> Result<Vec<PathBuf>, String> {
        let names: Vec<String> = self.files.iter().map(|(n, _)| n.clone()).collect();
        self.prepare(names.iter().map(String::as_str), force)?;
        let handle = &self.opened.as_ref().expect("prepared").handle;
        let mut temps: Vec<String> = Vec::new();
        let cleanup = |temps: &[String]| {
            for t in temps {
                let _ = handle.remove(t);
                interrupt::forget(&self.dir.join(t));
            }
        };
        for (name, contents) in &self.files {
            let tmp = format!(".{name}.tmp-{}", std::process::id());
            // Exclusive: never through a file or symlink that appeared at this name. Registered
            // first, so that a signal from here on removes it (docs in `interrupt`).
            interrupt::register(self.dir.join(&tmp));
            let written = handle.create(&tmp, true).and_then(|mut f| {
                temps.push(tmp.clone());
                f.write_all(contents)?;
                f.sync_all()
            });
            if let Err(e) = written {
                interrupt::forget(&self.dir.join(&tmp));
                cleanup(&temps);
                return Err(format!("cannot write `{}`: {e} (no file of the run was written)", self.dir.join(name).display()));
            }
        }
        interrupt::test_signal_at("temporaries");
        if !handle.is_at(&self.dir) {
            cleanup(&temps);
            return Err(format!(
                "`{}` was replaced while the run was writing it (it no longer names the directory that was checked and locked); no file of the run was written",
                self.dir.display()
            ));
        }
        // A signal from here on waits for the last rename: all files are replaced, or (a
        // rename failed) the remaining temporaries are removed.
        let mut renaming = interrupt::Renaming::start();
        let mut targets = Vec::new();
        for (i, ((name, _), tmp)) in self.files.iter().zip(&temps).enumerate() {
            let target = self.dir.join(name);
            if i == 1 {
                interrupt::test_signal_at("renaming");
            }
            if let Err(e) = handle.rename(tmp, name) {
                for t in &temps[i..] {
                    let _ = handle.remove(t);
                    renaming.done(&self.dir.join(t));
                }
                return Err(format!("cannot write `{}`: {e}", target.display()));
            }
            renaming.done(&self.dir.join(tmp));
            targets.push(target);
        }
        Ok(targets)
    }
}

/// Opens and locks `.ergc-lock` in `handle`'s directory (`dir` for messages): refused when
/// another run holds it. A lock file that a finishing run removed between our open and our lock
/// is not a lock: the name must still hold the file locked, else it is opened again.
fn lock(handle: &DirHandle, dir: &Path) -> Result<File, String> {
    for _ in 0..8 {
        if handle.kind(LOCK) == Some(Kind::Symlink) {
            return Err(format!("refusing to write through the symlink `{}`", dir.join(LOCK).display()));
        }
        let lock = handle.create(LOCK, false).map_err(|e| format!("cannot lock `{}`: {e}", dir.display()))?;
        lock.try_lock().map_err(|_| format!("`{}` is being written by another ergc run", dir.display()))?;
        if handle.holds(LOCK, &lock) {
            return Ok(lock);
        }
    }
    Err(format!("cannot lock `{}`: its lock file keeps being replaced", dir.display()))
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

    /// The directory swapped for a symlink after it was opened and locked: nothing is written
    /// through the symlink, nothing into the moved directory, and the write is refused.
    #[cfg(unix)]
    #[test]
    fn a_directory_swapped_after_the_lock_is_refused() {
        let dir = scratch("swap");
        std::fs::create_dir_all(dir.join("elsewhere")).unwrap();
        let out = dir.join("out");
        let mut set = OutputSet::open(&out, &["a.txt", "b.txt"], false).unwrap();
        set.add("a.txt", "a");
        set.add("b.txt", "b");
        std::fs::rename(&out, dir.join("out.old")).unwrap();
        std::os::unix::fs::symlink(dir.join("elsewhere"), &out).unwrap();
        let e = set.write(false).unwrap_err();
        assert!(e.contains("was replaced"), "{e}");
        assert_eq!(std::fs::read_dir(dir.join("elsewhere")).unwrap().count(), 0, "written through the symlink");
        let left: Vec<_> = std::fs::read_dir(dir.join("out.old")).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert!(left.iter().all(|n| n == LOCK), "{left:?}");
        drop(set);
        assert_eq!(std::fs::read_dir(dir.join("out.old")).unwrap().count(), 0, "the lock file is removed on drop");
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A finished set leaves only its files: the lock file goes when the set is dropped, and a
    /// new set can lock the directory again.
    #[test]
    fn the_lock_file_is_removed_when_the_set_is_dropped() {
        let dir = scratch("unlock");
        let mut set = OutputSet::open(&dir, &["a.txt"], false).unwrap();
        assert!(dir.join(LOCK).exists());
        set.add("a.txt", "a");
        set.write(false).unwrap();
        drop(set);
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(left, ["a.txt"]);
        let again = OutputSet::open(&dir, &["b.txt"], false).unwrap();
        assert!(OutputSet::open(&dir, &["c.txt"], false).is_err_and(|e| e.contains("another ergc run")));
        drop(again);
        let _ = std::fs::remove_dir_all(&dir);
    }
}

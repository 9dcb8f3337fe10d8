//! Writing run outputs safely: only under `--out`, never over an existing file without
//! `--force` (and then through a temporary file and a rename), never through a symlink.

use std::path::{Path, PathBuf};

/// Files to write into one directory.
pub struct OutputSet {
    dir: PathBuf,
    files: Vec<(String, Vec<u8>)>,
}

impl OutputSet {
    /// An empty set for `dir`.
    pub fn new(dir: PathBuf) -> Self {
        OutputSet { dir, files: Vec::new() }
    }

    /// Adds a file `name` (a plain file name, no separators).
    pub fn add(&mut self, name: &str, contents: impl Into<Vec<u8>>) {
        self.files.push((name.to_string(), contents.into()));
    }

    /// [`OutputSet::write`] for a command: a refusal is diagnostic E0106 (returns `false`); the
    /// files written are listed on standard error unless `quiet`.
    pub(crate) fn commit(&self, session: &mut super::session::Session, force: bool, quiet: bool) -> bool {
        match self.write(force) {
            Ok(paths) => {
                if !quiet {
                    eprintln!("wrote {}", paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "));
                }
                true
            }
            Err(e) => {
                session.emit(&[ergc::diagnostics::Diagnostic::error(ergc::diagnostics::Code::E0106, e)]);
                false
            }
        }
    }

    /// Writes every file, or none: checks all targets first.
    pub fn write(&self, force: bool) -> Result<Vec<PathBuf>, String> {
        if let Ok(meta) = std::fs::symlink_metadata(&self.dir) {
            if meta.file_type().is_symlink() {
                return Err(format!("refusing to write through the symlink `{}`", self.dir.display()));
            }
            if !meta.is_dir() {
                return Err(format!("`{}` exists and is not a directory", self.dir.display()));
            }
        }
        let mut targets = Vec::new();
        for (name, _) in &self.files {
            if name.contains('/') || name.contains('\\') || name == ".." || name == "." || name.is_empty() {
                return Err(format!("refusing to write `{name}` outside the output directory"));
            }
            let target = self.dir.join(name);
            if let Ok(meta) = std::fs::symlink_metadata(&target) {
                if meta.file_type().is_symlink() {
                    return Err(format!("refusing to write through the symlink `{}`", target.display()));
                }
                if !force {
                    return Err(format!("`{}` already exists (use --force to overwrite it)", target.display()));
                }
            }
            targets.push(target);
        }
        std::fs::create_dir_all(&self.dir).map_err(|e| format!("cannot create `{}`: {e}", self.dir.display()))?;
        for ((name, contents), target) in self.files.iter().zip(&targets) {
            let tmp = self.dir.join(format!(".{name}.tmp-{}", std::process::id()));
            std::fs::write(&tmp, contents).map_err(|e| format!("cannot write `{}`: {e}", tmp.display()))?;
            std::fs::rename(&tmp, target).map_err(|e| format!("cannot write `{}`: {e}", target.display()))?;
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
        assert_eq!(std::fs::read_to_string(dir.join("a.txt")).unwrap(), "new a");
        assert_eq!(std::fs::read_to_string(dir.join("b.txt")).unwrap(), "new b");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

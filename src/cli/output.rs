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

//! Output folders that appear whole or not at all: every file is written into a hidden
//! staging folder beside the target (`.NAME.partial`), which is renamed into place when the run
//! succeeds. An interrupted or failed run leaves the previous results untouched; once it has
//! checkpointed a chunk, its staging folder stays for `--resume`.

use crate::error::InputError;
use crate::report::OutFile;
use anyhow::{Context, Result};
use std::fs;
use std::path::{Path, PathBuf};

pub struct Staged {
    target: PathBuf,
    stage: PathBuf,
    /// Parent folders this run created, deepest first: removed again if the run fails.
    created: Vec<PathBuf>,
    committed: bool,
    resuming: bool,
    /// Set once the stage holds a checkpoint: a failure then keeps it.
    keep: bool,
}

/// `.NAME.TAG` beside `target` (with this process's id when `unique`).
fn sibling(target: &Path, tag: &str, unique: bool) -> PathBuf {
    let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    let pid = if unique { format!("-{}", std::process::id()) } else { String::new() };
    target.with_file_name(format!(".{name}.{tag}{pid}"))
}

/// Refuses an output path that exists (unless `force`) or is not a folder.
pub fn check_target(target: &Path, force: bool, flag: &str) -> Result<(), InputError> {
    if target.exists() {
        if !target.is_dir() {
            return Err(InputError::new(format!(
                "{flag} {} is a file, not a folder: give a folder path",
                target.display()
            )));
        }
        if !force {
            return Err(InputError::new(format!(
                "output folder {} exists: pass --force to replace it, or --out another folder",
                target.display()
            )));
        }
    }
    Ok(())
}

impl Staged {
    /// Checks the target and prepares the staging folder (so an unwritable place fails now,
    /// before any trial runs). With `resume`, an interrupted run's staging folder is reused.
    pub fn begin(target: &Path, force: bool, resume: bool) -> Result<Staged> {
        check_target(target, force, "--out")?;
        let stage = sibling(target, "partial", false);
        if stage.exists() && !resume {
            if !force {
                return Err(InputError::new(format!(
                    "an interrupted run left {}: pass --resume to finish it, or --force to start over",
                    stage.display()
                ))
                .into());
            }
            fs::remove_dir_all(&stage).with_context(|| format!("cannot clear {}", stage.display()))?;
        }
        if resume && !stage.is_dir() {
            return Err(InputError::new(format!(
                "--resume: there is no interrupted run to finish ({} does not exist)",
                stage.display()
            ))
            .into());
        }
        let created: Vec<PathBuf> = target
            .ancestors()
            .skip(1)
            .filter(|p| !p.as_os_str().is_empty() && !p.exists())
            .map(Path::to_path_buf)
            .collect();
        if let Some(parent) = created.first() {
            fs::create_dir_all(parent).with_context(|| format!("cannot create {}", parent.display()))?;
        }
        let staged =
            Staged { target: target.to_path_buf(), stage, created, committed: false, resuming: resume, keep: resume };
        if !resume {
            fs::create_dir(&staged.stage).with_context(|| format!("cannot write to {}", staged.stage.display()))?;
        }
        Ok(staged)
    }

    pub fn resuming(&self) -> bool {
        self.resuming
    }

    /// From now on a failure keeps the staging folder (it holds a checkpoint).
    pub fn keep_on_failure(&mut self) {
        self.keep = true;
    }

    pub fn kept(&self) -> bool {
        self.keep
    }

    pub fn stage(&self) -> &Path {
        &self.stage
    }

    /// Where to write `file` now.
    pub fn path(&self, file: &str) -> PathBuf {
        self.stage.join(file)
    }

    /// Moves the finished folder into place, replacing an old one.
    pub fn commit(mut self) -> Result<PathBuf> {
        let old = sibling(&self.target, "old", true);
        let had_old = self.target.exists();
        if had_old {
            fs::rename(&self.target, &old).with_context(|| format!("cannot move aside {}", self.target.display()))?;
        }
        fs::rename(&self.stage, &self.target).with_context(|| format!("cannot create {}", self.target.display()))?;
        self.committed = true;
        if had_old {
            fs::remove_dir_all(&old).with_context(|| format!("cannot remove {}", old.display()))?;
        }
        Ok(self.target.clone())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.committed && !self.keep {
            let _ = fs::remove_dir_all(&self.stage);
            for dir in &self.created {
                let _ = fs::remove_dir(dir); // only succeeds while empty
            }
        }
    }
}

/// Writes one file through a temporary name beside it, so the file is whole or absent.
pub fn write_atomic(path: &Path, write: impl FnOnce(&mut dyn std::io::Write) -> Result<()>) -> Result<()> {
    let tmp = sibling(path, "partial", true);
    let result = (|| {
        let mut f =
            std::io::BufWriter::new(fs::File::create(&tmp).with_context(|| format!("cannot write {}", tmp.display()))?);
        write(&mut f)?;
        use std::io::Write;
        f.flush()?;
        fs::rename(&tmp, path).with_context(|| format!("cannot create {}", path.display()))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Writes each file into `dir`, each through `write_atomic`.
pub fn write_files(dir: &Path, files: &[OutFile]) -> Result<()> {
    for f in files {
        write_atomic(&dir.join(&f.name), |w| Ok(w.write_all(&f.bytes)?))?;
    }
    Ok(())
}

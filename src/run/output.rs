//! Output folders that appear whole or not at all: every file is written into a hidden
//! staging folder beside the target (`.NAME.partial`), which is renamed into place when the run
//! succeeds. An interrupted or failed run leaves the previous results untouched; once it has
//! checkpointed a chunk, its staging folder stays for `--resume`. One process at a time writes
//! a folder (`run::lock`), and `--force` replaces only a swarmplc result.

use crate::error::InputError;
use crate::report::OutFile;
use crate::run::lock::{sibling, FolderLock};
use crate::run::manifest::MANIFEST;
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
    /// Whether the stage is this run's (created or taken over for --resume): only then may a
    /// failure remove it.
    owned: bool,
    lock: Option<FolderLock>,
}

/// Names a swarmplc folder holds: its tables and files, figures, and the temporary names
/// `write_atomic` uses (dot files).
fn ours(name: &str) -> bool {
    const FILES: [&str; 9] = [
        "trials.csv",
        "curves.csv",
        "summary.csv",
        "pairs.csv",
        "claims.csv",
        "report.html",
        "accumulators.json",
        "checkpoint.json",
        "manifest.json",
    ];
    FILES.contains(&name) || name.starts_with("fig_") || name.starts_with('.')
}

/// A few of the names in `dir` that are not ours, for messages.
fn foreign(dir: &Path) -> Vec<String> {
    let names =
        fs::read_dir(dir).map(|r| r.filter_map(|e| e.ok()).map(|e| e.file_name().to_string_lossy().into_owned()));
    names.map(|n| n.filter(|n| !ours(n)).take(3).collect()).unwrap_or_default()
}

fn is_empty(dir: &Path) -> bool {
    fs::read_dir(dir).is_ok_and(|mut r| r.next().is_none())
}

/// Refuses targets no run may replace: `.`, `..`, `/`, the working folder, the home folder,
/// or a folder that holds one of them.
fn check_place(target: &Path, flag: &str) -> Result<(), InputError> {
    let refuse = || {
        InputError::new(format!(
            "{flag} {} is not allowed: a result needs a folder of its own, not the working or home folder or one that holds them",
            target.display()
        ))
    };
    if target.as_os_str().is_empty() || target.file_name().is_none() {
        return Err(refuse());
    }
    let canon = |p: &Path| p.canonicalize().ok();
    if let Some(t) = canon(target) {
        let protected = [std::env::current_dir().ok(), std::env::var_os("HOME").map(PathBuf::from)];
        if t.parent().is_none() || protected.iter().flatten().filter_map(|p| canon(p)).any(|p| p.starts_with(&t)) {
            return Err(refuse());
        }
    }
    Ok(())
}

/// Refuses an output path that exists (unless `force`), is not a folder, or, with `force`,
/// is a folder that is neither empty nor a swarmplc result.
pub fn check_target(target: &Path, force: bool, flag: &str) -> Result<(), InputError> {
    check_place(target, flag)?;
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
        let other = foreign(target);
        if !is_empty(target) && (!target.join(MANIFEST).is_file() || !other.is_empty()) {
            return Err(InputError::new(format!(
                "{flag} {} is not a swarmplc result (it holds {}): --force replaces only a result folder (one with its manifest.json) or an empty folder; give another --out",
                target.display(),
                if other.is_empty() { "no manifest.json".to_string() } else { other.join(", ") }
            )));
        }
    }
    Ok(())
}

impl Staged {
    /// Takes the folder's lock, checks the target and prepares the staging folder (so an
    /// unwritable place fails now, before any trial runs). With `resume`, an interrupted run's
    /// staging folder is reused.
    pub fn begin(target: &Path, force: bool, resume: bool) -> Result<Staged> {
        check_place(target, "--out")?;
        let created: Vec<PathBuf> = target
            .ancestors()
            .skip(1)
            .filter(|p| !p.as_os_str().is_empty() && !p.exists())
            .map(Path::to_path_buf)
            .collect();
        let mut staged = Staged {
            target: target.to_path_buf(),
            stage: sibling(target, "partial"),
            created,
            committed: false,
            resuming: resume,
            keep: resume,
            owned: false,
            lock: None,
        };
        if let Some(parent) = staged.created.first() {
            fs::create_dir_all(parent).with_context(|| format!("cannot create {}", parent.display()))?;
        }
        staged.lock = Some(FolderLock::acquire(target)?);
        check_target(target, force, "--out")?;
        let stage = &staged.stage;
        if stage.exists() && !resume {
            if !force {
                return Err(InputError::new(format!(
                    "an interrupted run left {}: pass --resume to finish it, or --force to start over",
                    stage.display()
                ))
                .into());
            }
            if !stage.is_dir() || !foreign(stage).is_empty() {
                return Err(InputError::new(format!(
                    "{} is not an interrupted swarmplc run: --force removes only those; move it away",
                    stage.display()
                ))
                .into());
            }
            fs::remove_dir_all(stage).with_context(|| format!("cannot clear {}", stage.display()))?;
        }
        if resume && !stage.is_dir() {
            return Err(InputError::new(format!(
                "--resume: there is no interrupted run to finish ({} does not exist)",
                stage.display()
            ))
            .into());
        }
        if !resume {
            fs::create_dir(stage).with_context(|| format!("cannot write to {}", stage.display()))?;
        }
        staged.owned = true;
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
        let old = sibling(&self.target, &format!("old-{}", std::process::id()));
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
        if self.owned && !self.committed && !self.keep {
            let _ = fs::remove_dir_all(&self.stage);
        }
        // The lock file goes before the folders it sits in.
        self.lock.take();
        if !self.committed && !self.keep {
            for dir in &self.created {
                let _ = fs::remove_dir(dir); // only succeeds while empty
            }
        }
    }
}

/// Writes one file through a temporary name beside it, so the file is whole or absent.
pub fn write_atomic(path: &Path, write: impl FnOnce(&mut dyn std::io::Write) -> Result<()>) -> Result<()> {
    let tmp = sibling(path, &format!("partial-{}", std::process::id()));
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

//! Output folders that appear whole or not at all: every file is written into a hidden
//! staging folder beside the target (`.NAME.partial` for a run or merge, `.NAME.rebuild` for
//! `report`), which replaces the target in one exchange when the work has succeeded. An
//! interrupted or failed run leaves the previous results untouched; once it has checkpointed a
//! chunk, its staging folder (checkpoint included) stays for `--resume`, also when the final
//! exchange fails. Everything that can fail at the end (a link with no folder behind it, a
//! mount point, a name too long for the names beside it) is checked before any trial runs. One
//! process at a time writes a folder (`run::lock`), and `--force` replaces only the files a
//! result's manifest lists.

use crate::error::InputError;
use crate::report::OutFile;
use crate::run::checkpoint::CHECKPOINT;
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
    /// A run or merge replaces only a result (checked again at the end: a folder may have
    /// appeared meanwhile); a report's copy carries the user's files along.
    replaces_result: bool,
    lock: Option<FolderLock>,
}

/// Whether `name` is a file swarmplc writes into a staging folder: its tables and state
/// files, figures, and `write_atomic`'s temporary names of those.
fn ours(name: &str) -> bool {
    const FILES: [&str; 12] = [
        "trials.csv",
        "curves.csv",
        "summary.csv",
        "pairs.csv",
        "claims.csv",
        "cost.csv",
        "report.html",
        crate::report::latex::CLAIMS_TEX,
        crate::report::latex::SUMMARY_TEX,
        "accumulators.json",
        CHECKPOINT,
        MANIFEST,
    ];
    let base = temporary_of(name).unwrap_or(name);
    let figure = base.starts_with("fig_") && [".svg", ".png", ".pdf"].iter().any(|e| base.ends_with(e));
    FILES.contains(&base) || figure
}

/// The file `write_atomic` was writing when it left the temporary `name` (`.FILE.partial-PID`).
fn temporary_of(name: &str) -> Option<&str> {
    let (base, pid) = name.strip_prefix('.')?.rsplit_once(".partial-")?;
    (!pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit())).then_some(base)
}

/// The entries of `dir` that `keep` does not accept, or that are not regular files (a folder,
/// a link), by name, sorted.
fn strangers(dir: &Path, keep: impl Fn(&str) -> bool) -> Result<Vec<String>> {
    let mut out = Vec::new();
    for e in fs::read_dir(dir).with_context(|| format!("cannot list {}", dir.display()))? {
        let e = e.with_context(|| format!("cannot list {}", dir.display()))?;
        let name = e.file_name().to_string_lossy().into_owned();
        if !e.file_type().is_ok_and(|t| t.is_file()) || !keep(&name) {
            out.push(name);
        }
    }
    out.sort();
    Ok(out)
}

/// "a, b, c" or "a, b, c and 4 more".
fn some_of(names: &[String]) -> String {
    let shown = names.iter().take(3).cloned().collect::<Vec<_>>().join(", ");
    match names.len() {
        n if n > 3 => format!("{shown} and {} more", n - 3),
        _ => shown,
    }
}

/// The names a result folder's manifest lists (its files, itself), read leniently: any
/// version's manifest lists its files the same way.
fn listed(dir: &Path) -> Result<Option<Vec<String>>> {
    let path = dir.join(MANIFEST);
    if !path.symlink_metadata().is_ok_and(|m| m.is_file()) {
        return Ok(None);
    }
    let m: serde_json::Value = crate::run::json::read_json(&path)?;
    let files = m.get("files").and_then(|f| f.as_array());
    let names = files.map(|f| f.iter().filter_map(|r| r.get("name")?.as_str().map(String::from)).collect::<Vec<_>>());
    Ok(names.map(|mut n| {
        n.push(MANIFEST.into());
        n
    }))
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

/// The folder `target` names: itself, or where a symbolic link to a folder points (so the
/// link keeps pointing at the result); a link that points nowhere is refused.
pub fn resolve(target: &Path, flag: &str) -> Result<PathBuf, InputError> {
    if !target.symlink_metadata().is_ok_and(|m| m.file_type().is_symlink()) {
        return Ok(target.to_path_buf());
    }
    let to = fs::read_link(target).map(|p| p.display().to_string()).unwrap_or_default();
    target.canonicalize().map_err(|_| {
        InputError::new(format!(
            "{flag} {} is a symbolic link to {to}, which does not exist: give the folder itself, or make it first",
            target.display()
        ))
    })
}

/// Whether `dir` is a mount point: a folder on another device than its parent.
fn mount_point(dir: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let parent = dir.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        matches!((fs::metadata(dir), fs::metadata(parent)), (Ok(a), Ok(b)) if a.dev() != b.dev())
    }
    #[cfg(not(unix))]
    {
        let _ = dir;
        false
    }
}

/// Refuses an output path that exists (unless `force`), is not a folder or is a mount point,
/// or, with `force`, holds anything its manifest does not list.
pub fn check_target(target: &Path, force: bool, flag: &str) -> Result<()> {
    check_place(target, flag)?;
    if !target.exists() {
        return Ok(());
    }
    if !target.is_dir() {
        let msg = format!("{flag} {} is a file, not a folder: give a folder path", target.display());
        return Err(InputError::new(msg).into());
    }
    if mount_point(target) {
        return Err(InputError::new(format!(
            "{flag} {} is a mount point: a result replaces its folder, which a mount point cannot be; give a folder inside it",
            target.display()
        ))
        .into());
    }
    if !force {
        return Err(InputError::new(format!(
            "output folder {} exists: pass --force to replace it, or --out another folder",
            target.display()
        ))
        .into());
    }
    let names = listed(target)?;
    let known = |n: &str| {
        let n = temporary_of(n).unwrap_or(n);
        n == CHECKPOINT || names.as_ref().is_some_and(|l| l.iter().any(|m| m == n))
    };
    let other = strangers(target, known)?;
    if other.is_empty() {
        return Ok(());
    }
    let (t, some) = (target.display(), some_of(&other));
    Err(InputError::new(match names {
        None => format!(
            "{flag} {t} is not a swarmplc result (it holds {some} and no manifest.json): --force replaces only a result folder or an empty folder; give another --out"
        ),
        Some(_) => format!(
            "{flag} {t} holds {some}, which its manifest.json does not list: --force replaces only the files a result's manifest lists; move them out, or give another --out"
        ),
    })
    .into())
}

/// Removes a staging folder left by a process that died, after checking that it holds only
/// swarmplc's files.
fn clear_stage(stage: &Path) -> Result<()> {
    if !stage.symlink_metadata().is_ok_and(|m| m.is_dir()) {
        let msg = format!("{} is in the way: it is not a swarmplc staging folder; move it away", stage.display());
        return Err(InputError::new(msg).into());
    }
    let other = strangers(stage, ours)?;
    if !other.is_empty() {
        return Err(InputError::new(format!(
            "{} is not a swarmplc staging folder (it holds {}): move it away",
            stage.display(),
            some_of(&other)
        ))
        .into());
    }
    fs::remove_dir_all(stage).with_context(|| format!("cannot clear {}", stage.display()))
}

/// Creates and removes the names the final exchange needs beside `target`, so a name too
/// long, or a folder not writable, fails now and not after the work.
fn probe_names(target: &Path) -> Result<()> {
    let aside = sibling(target, &format!("old-{}", std::process::id()));
    fs::create_dir(&aside).map_err(|e| {
        InputError::new(format!(
            "--out {}: cannot create {} beside it ({e}); give a shorter or writable path",
            target.display(),
            aside.display()
        ))
    })?;
    fs::remove_dir(&aside).with_context(|| format!("cannot remove {}", aside.display()))
}

impl Staged {
    fn new(target: &Path, tag: &str, resume: bool) -> Result<Staged> {
        let created: Vec<PathBuf> = target
            .ancestors()
            .skip(1)
            .filter(|p| !p.as_os_str().is_empty() && !p.exists())
            .map(Path::to_path_buf)
            .collect();
        let mut staged = Staged {
            target: target.to_path_buf(),
            stage: sibling(target, tag),
            created,
            committed: false,
            resuming: resume,
            keep: resume,
            owned: false,
            replaces_result: true,
            lock: None,
        };
        if let Some(parent) = staged.created.first() {
            fs::create_dir_all(parent).with_context(|| format!("cannot create {}", parent.display()))?;
        }
        staged.lock = Some(FolderLock::acquire(target)?);
        probe_names(target)?;
        Ok(staged)
    }

    /// Takes the folder's lock, checks the target and prepares the staging folder (so an
    /// unwritable place fails now, before any trial runs). With `resume`, an interrupted run's
    /// staging folder is reused. A staging folder left without a checkpoint (a merge or a run
    /// killed before its first chunk) holds nothing to resume and is cleared.
    pub fn begin(target: &Path, force: bool, resume: bool) -> Result<Staged> {
        check_place(target, "--out")?;
        let mut staged = Staged::new(target, "partial", resume)?;
        check_target(target, force, "--out")?;
        let stage = &staged.stage;
        let resumable = stage.join(CHECKPOINT).symlink_metadata().is_ok();
        if stage.symlink_metadata().is_ok() && !resume {
            if resumable && !force {
                return Err(InputError::new(format!(
                    "an interrupted run left {}: pass --resume to finish it (swarmplc run), or --force to start over",
                    stage.display()
                ))
                .into());
            }
            clear_stage(stage)?;
        }
        if resume && !resumable {
            return Err(InputError::new(format!(
                "--resume: there is no interrupted run to finish ({} holds no checkpoint)",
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

    /// Under the finished result folder's lock, a staging folder that holds what `target`
    /// holds (hard links, or copies where the file system has none), for `report` to replace
    /// files in and then exchange. Folders inside the result are refused: they cannot be linked.
    pub fn rebuild(target: &Path) -> Result<Staged> {
        let mut staged = Staged::new(target, "rebuild", false)?;
        staged.replaces_result = false;
        let stage = staged.stage.clone();
        if stage.symlink_metadata().is_ok() {
            // Only a `report` under this lock writes there: what is left is a dead one's.
            fs::remove_dir_all(&stage).with_context(|| format!("cannot clear {}", stage.display()))?;
        }
        let folders = strangers(target, |_| true)?
            .into_iter()
            .filter(|n| target.join(n).symlink_metadata().is_ok_and(|m| m.is_dir()))
            .collect::<Vec<_>>();
        if !folders.is_empty() {
            return Err(InputError::new(format!(
                "{} holds the folder{} {}: report rebuilds a copy of the result folder and replaces it whole, which folders inside it would not survive; move them out",
                target.display(),
                if folders.len() > 1 { "s" } else { "" },
                some_of(&folders)
            ))
            .into());
        }
        fs::create_dir(&stage).with_context(|| format!("cannot write to {}", stage.display()))?;
        staged.owned = true;
        for e in fs::read_dir(target).with_context(|| format!("cannot list {}", target.display()))? {
            let name = e?.file_name();
            let (from, to) = (target.join(&name), stage.join(&name));
            if fs::hard_link(&from, &to).is_err() {
                fs::copy(&from, &to)
                    .with_context(|| format!("cannot copy {} into {}", from.display(), stage.display()))?;
            }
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

    /// Puts the finished folder in place of the target in one exchange (or, where the file
    /// system cannot exchange, two renames, undone if the second fails), then drops the old
    /// folder and the run's checkpoint. On failure the staging folder stays as it was.
    pub fn commit(mut self) -> Result<PathBuf> {
        let (target, stage) = (self.target.clone(), self.stage.clone());
        if self.replaces_result {
            check_target(&target, true, "--out").with_context(|| {
                format!(
                    "{} appeared or changed during the work; the finished work stays in {}",
                    target.display(),
                    stage.display()
                )
            })?;
        }
        let cannot = || format!("cannot put {} in place of {}", stage.display(), target.display());
        let old = if !target.exists() {
            fs::rename(&stage, &target).with_context(cannot)?;
            None
        } else if exchange(&stage, &target).is_ok() {
            Some(stage.clone())
        } else {
            let aside = sibling(&target, &format!("old-{}", std::process::id()));
            fs::rename(&target, &aside).with_context(cannot)?;
            if let Err(e) = fs::rename(&stage, &target) {
                let _ = fs::rename(&aside, &target);
                return Err(e).with_context(cannot);
            }
            Some(aside)
        };
        self.committed = true;
        // The checkpoint served the staging folder; a result has none.
        let _ = fs::remove_file(target.join(CHECKPOINT));
        if let Some(old) = old {
            if let Err(e) = fs::remove_dir_all(&old) {
                eprintln!(
                    "warning: {} is in place, but its previous version {} could not be removed: {e}",
                    target.display(),
                    old.display()
                );
            }
        }
        Ok(target)
    }
}

/// Exchanges two paths atomically (Linux `renameat2(RENAME_EXCHANGE)`).
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    use std::ffi::CString;
    use std::os::unix::ffi::OsStrExt;
    let c = |p: &Path| CString::new(p.as_os_str().as_bytes()).map_err(std::io::Error::other);
    let (a, b) = (c(a)?, c(b)?);
    // SAFETY: two valid NUL-terminated paths; the call reads them only.
    let r = unsafe { libc::renameat2(libc::AT_FDCWD, a.as_ptr(), libc::AT_FDCWD, b.as_ptr(), libc::RENAME_EXCHANGE) };
    if r == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

#[cfg(not(target_os = "linux"))]
fn exchange(_: &Path, _: &Path) -> std::io::Result<()> {
    Err(std::io::Error::from(std::io::ErrorKind::Unsupported))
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
/// Errors name the file, not its temporary name.
pub fn write_atomic(path: &Path, write: impl FnOnce(&mut dyn std::io::Write) -> Result<()>) -> Result<()> {
    let tmp = sibling(path, &format!("partial-{}", std::process::id()));
    let result = (|| -> Result<()> {
        let mut f = std::io::BufWriter::new(fs::File::create(&tmp)?);
        write(&mut f)?;
        use std::io::Write;
        f.flush()?;
        fs::rename(&tmp, path)?;
        Ok(())
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result.with_context(|| format!("cannot write {}", path.display()))
}

/// Writes each file into `dir`, each through `write_atomic`.
pub fn write_files(dir: &Path, files: &[OutFile]) -> Result<()> {
    for f in files {
        write_atomic(&dir.join(&f.name), |w| Ok(w.write_all(&f.bytes)?))?;
    }
    Ok(())
}

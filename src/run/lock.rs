//! One writer per output folder: an advisory lock (flock) on `.NAME.lock` beside the folder,
//! held for as long as a run, merge or report writes there. The lock dies with its process, so
//! a run killed with SIGKILL leaves a lock file that the next run takes over.

use crate::error::InputError;
use anyhow::{Context, Result};
use std::fs::{File, OpenOptions, TryLockError};
use std::path::{Path, PathBuf};

/// A held lock on an output folder; released (and its file removed) when dropped.
pub struct FolderLock {
    path: PathBuf,
    _file: File,
}

/// `.NAME.TAG` beside `target`.
pub fn sibling(target: &Path, tag: &str) -> PathBuf {
    let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    target.with_file_name(format!(".{name}.{tag}"))
}

/// Whether `file` is still the file at `path` (the previous holder may have removed it between
/// our open and our lock).
fn still_there(file: &File, path: &Path) -> Result<bool> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let (a, b) = (file.metadata()?, std::fs::metadata(path));
        Ok(b.is_ok_and(|b| (a.dev(), a.ino()) == (b.dev(), b.ino())))
    }
    #[cfg(not(unix))]
    {
        let _ = (file, path);
        Ok(true)
    }
}

impl FolderLock {
    /// Takes the lock of `target` at once, or refuses (exit 2) naming the folder.
    pub fn acquire(target: &Path) -> Result<FolderLock> {
        let path = sibling(target, "lock");
        loop {
            let file = OpenOptions::new()
                .create(true)
                .truncate(false)
                .read(true)
                .write(true)
                .open(&path)
                .with_context(|| format!("cannot write to {}", path.display()))?;
            match file.try_lock() {
                Ok(()) => {}
                Err(TryLockError::WouldBlock) => {
                    return Err(InputError::new(format!(
                        "{} is held by another swarmplc run (lock {}): wait for it to finish, or give another --out",
                        target.display(),
                        path.display()
                    ))
                    .into())
                }
                Err(TryLockError::Error(e)) => {
                    return Err(e).with_context(|| format!("cannot lock {}", path.display()))
                }
            }
            if still_there(&file, &path)? {
                return Ok(FolderLock { path, _file: file });
            }
        }
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        // Removed while still held: a run that opens it now finds it gone and makes its own.
        let _ = std::fs::remove_file(&self.path);
    }
}

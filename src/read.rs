//! Reading the files a user names or a result folder holds: regular files only (a FIFO would
//! block, `/dev/zero` never ends) and at most a stated size, each refused with its name.

use crate::error::InputError;
use std::fs::File;
use std::io::Read;
use std::path::Path;

/// The largest experiment file: a sweep of a thousand values is a few tens of KiB.
pub const EXPERIMENT_BYTES: u64 = 4 << 20;
/// The largest state file (manifest, checkpoint, accumulators): a checkpoint of 500 α × 8
/// schemes is about 0.5 GB.
pub const STATE_BYTES: u64 = 4 << 30;

/// Opens `path` for reading if it is a regular file (a link to one included). Opened without
/// blocking, then checked on the open file, so a FIFO put in its place cannot hang the read.
pub fn open(path: &Path) -> Result<File, InputError> {
    let cannot = |e: std::io::Error| InputError::new(format!("cannot read {}: {e}", path.display()));
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    let file = options.open(path).map_err(cannot)?;
    let kind = file.metadata().map_err(cannot)?.file_type();
    if !kind.is_file() {
        let what = if kind.is_dir() { "a folder" } else { "not a regular file (a device, FIFO or socket)" };
        return Err(InputError::new(format!("{} is {what}: give a file", path.display())));
    }
    Ok(file)
}

/// The text of the regular file `path`, refused when longer than `limit` bytes (`what` names
/// the kind of file: "an experiment file", "manifest.json").
pub fn text(path: &Path, limit: u64, what: &str) -> Result<String, InputError> {
    let file = open(path)?;
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| InputError::new(format!("cannot read {}: {e}", path.display())))?;
    if bytes.len() as u64 > limit {
        return Err(InputError::new(format!(
            "{} is larger than {} MiB, the most {what} may be: give the right file",
            path.display(),
            limit >> 20
        )));
    }
    String::from_utf8(bytes).map_err(|_| InputError::new(format!("{} is not UTF-8 text ({what} is)", path.display())))
}

//! What a result folder's files were when they were written: size, rows (for the tables) and
//! SHA-256, recorded in the manifest and checked again before `report`, `merge` or `--resume`
//! read them, so a table edited, cut or replaced after the run is refused, not trusted.

use crate::error::InputError;
use anyhow::{Context, Result};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::io::Read;
use std::path::Path;

/// One file of a result folder as it was written.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileRecord {
    pub name: String,
    pub bytes: u64,
    /// Data rows of a CSV table (its lines after the header); None for other files.
    pub rows: Option<u64>,
    pub sha256: String,
}

/// The SHA-256 of some bytes, as lowercase hex.
pub fn hex(digest: impl AsRef<[u8]>) -> String {
    digest.as_ref().iter().map(|b| format!("{b:02x}")).collect()
}

/// Size, line count and hash of the first `limit` bytes of `path` (all of it when None).
pub fn digest(path: &Path, limit: Option<u64>) -> Result<(u64, u64, Sha256)> {
    let f = crate::read::open(path)?;
    let mut r = f.take(limit.unwrap_or(u64::MAX));
    let (mut hasher, mut bytes, mut lines) = (Sha256::new(), 0u64, 0u64);
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let k = r.read(&mut buf).with_context(|| format!("cannot read {}", path.display()))?;
        if k == 0 {
            break;
        }
        hasher.update(&buf[..k]);
        lines += buf[..k].iter().filter(|&&b| b == b'\n').count() as u64;
        bytes += k as u64;
    }
    Ok((bytes, lines, hasher))
}

impl FileRecord {
    /// The record of the file `name` in `dir` as it is now.
    pub fn of(dir: &Path, name: &str) -> Result<FileRecord> {
        let (bytes, lines, hasher) = digest(&dir.join(name), None)?;
        let rows = name.ends_with(".csv").then(|| lines.saturating_sub(1));
        Ok(FileRecord { name: name.to_string(), bytes, rows, sha256: hex(hasher.finalize()) })
    }

    /// The records of every file in `dir` but `except`, by name; a file `known` has a record
    /// of (its writer hashed it as it streamed) is not read again.
    pub fn all(dir: &Path, except: &[&str], known: &[FileRecord]) -> Result<Vec<FileRecord>> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .with_context(|| format!("cannot list {}", dir.display()))?
            .filter_map(|e| e.ok())
            .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| !n.starts_with('.') && !except.contains(&n.as_str()))
            .collect();
        names.sort();
        names
            .par_iter()
            .map(|n| match known.iter().find(|k| &k.name == n) {
                Some(k) => Ok(k.clone()),
                None => FileRecord::of(dir, n),
            })
            .collect()
    }

    fn describe(&self) -> String {
        let rows = self.rows.map(|r| format!("{r} rows, ")).unwrap_or_default();
        format!("{rows}{} bytes, SHA-256 {}…", self.bytes, &self.sha256[..12.min(self.sha256.len())])
    }
}

/// Checks that the files `names` of `dir` are as `records` say; refuses (exit 2) naming the
/// first file that is missing from the records, missing on disk, or different.
pub fn verify(dir: &Path, records: &[FileRecord], names: &[&str], what: &str) -> Result<()> {
    for name in names {
        let path = dir.join(name);
        let Some(want) = records.iter().find(|r| r.name == *name) else {
            return Err(InputError::new(format!(
                "{}: {what} records no {name}, so it cannot be checked",
                dir.display()
            ))
            .into());
        };
        if !path.is_file() {
            return Err(InputError::new(format!("{} is missing ({what} lists it)", path.display())).into());
        }
        let have = FileRecord::of(dir, name)?;
        if have != *want {
            return Err(InputError::new(format!(
                "{} does not match {what}: recorded {}, found {}; it changed after it was written",
                path.display(),
                want.describe(),
                have.describe()
            ))
            .into());
        }
    }
    Ok(())
}

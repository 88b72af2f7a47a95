//! Output: the JSON of docs/conventions.md §5, CSV profiles, and atomic file writing.
pub mod report;
pub mod vtu;

use crate::error::{Error, Result};
use std::path::Path;

/// Writes `bytes` to `path` atomically: to `path.tmp` in the same directory, then rename,
/// so that a reader never sees a partial file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    let io = |e| Error::Io {
        path: path.display().to_string(),
        source: e,
    };
    std::fs::write(&tmp, bytes).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::Io {
            path: path.display().to_string(),
            source: e,
        }
    })
}

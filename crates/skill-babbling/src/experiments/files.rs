//! Files of a run folder: written whole or not at all, read with errors that name the file.

use crate::error::{Error, Result};
use serde::Serialize;
use std::path::Path;

/// Writes `contents` to `path` through a temporary file and a rename, so that an interrupted
/// run never leaves a half-written file; a failed write removes its temporary file.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    use std::io::Write;
    let tmp = path.with_extension("tmp");
    // Synced before the rename that publishes it, so that a crash leaves the old file or the
    // whole new one.
    let written = std::fs::File::create(&tmp)
        .and_then(|mut f| {
            f.write_all(contents)?;
            f.sync_all()
        })
        .map_err(|e| Error::io("cannot write", &tmp, e))
        .and_then(|()| std::fs::rename(&tmp, path).map_err(|e| Error::io("cannot write", path, e)));
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

/// [`write_atomic`] of pretty-printed JSON.
pub fn write_json(path: &Path, value: &impl Serialize) -> Result<()> {
    let mut text =
        serde_json::to_vec_pretty(value).map_err(|e| Error::file(path, "JSON value", e))?;
    text.push(b'\n');
    write_atomic(path, &text)
}

/// Reads and parses a JSON file, naming the file in every error.
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path, what: &str) -> Result<T> {
    let text =
        std::fs::read(path).map_err(|e| Error::io(format!("cannot read {what}"), path, e))?;
    serde_json::from_slice(&text).map_err(|e| Error::file(path, what, e))
}

/// Creates `dir` and its parents.
pub fn create_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io("cannot create folder", dir, e))
}

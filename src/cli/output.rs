//! A run's output folder: created with its parents, each file written atomically (temporary
//! file, then rename) and its path printed.

use std::path::Path;

use anyhow::Context;
use ripe::io::write::{LogWriter, write_text_atomic};

/// Writes `text` to `dir/name` and prints the path.
pub fn put(dir: &Path, name: &str, text: &str) -> anyhow::Result<()> {
    let path = dir.join(name);
    write_text_atomic(&path, text).with_context(|| format!("writing {}", path.display()))?;
    super::say(path.display())
}

/// Finishes the log at `path` and prints the path.
pub fn finish_log(log: LogWriter, path: &Path) -> anyhow::Result<()> {
    log.finish()
        .with_context(|| format!("writing {}", path.display()))?;
    super::say(path.display())
}

/// Creates `dir` and its parents.
pub fn create_dir(dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))
}

//! Atomic file creation, used for every output file (HDF5, XDMF, PNG, JSON): the content is
//! written under a temporary name in the same directory (`<name>.tmp`, or `<stem>.tmp.<ext>`
//! for encoders that pick the format from the extension) and renamed onto the final name only
//! when complete. [`TempFileGuard`] removes the temporary file on drop unless committed, so a
//! failed or interrupted writer never leaves a final file behind (and cleans its temporary up
//! when it unwinds normally).

use std::ffi::OsString;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::OutputError;

/// `<name>.tmp` beside `path` (same directory, so the final rename never crosses file systems).
pub fn temp_path(path: &Path) -> PathBuf {
    let mut name: OsString = path.file_name().map(OsString::from).unwrap_or_default();
    name.push(".tmp");
    path.with_file_name(name)
}

/// `<stem>.tmp.<ext>` beside `path`: for writers that choose the format from the extension
/// (the image encoder behind plotters). Without an extension this is [`temp_path`].
pub fn temp_path_keep_extension(path: &Path) -> PathBuf {
    match (path.file_stem(), path.extension()) {
        (Some(stem), Some(ext)) => {
            let mut name = OsString::from(stem);
            name.push(".tmp.");
            name.push(ext);
            path.with_file_name(name)
        }
        _ => temp_path(path),
    }
}

/// Owns a temporary file destined to become `target`. Dropping it without [`commit`]
/// removes the temporary file (a missing file is not an error).
///
/// [`commit`]: TempFileGuard::commit
#[derive(Debug)]
pub struct TempFileGuard {
    tmp: PathBuf,
    target: PathBuf,
    armed: bool,
}

impl TempFileGuard {
    /// Guard for `target` with the temporary name [`temp_path`]`(target)`. Creates nothing.
    pub fn new(target: &Path) -> Self {
        Self::with_temp_path(target, temp_path(target))
    }

    /// Guard for `target` with an explicit temporary name (must be in the same directory).
    pub fn with_temp_path(target: &Path, tmp: PathBuf) -> Self {
        Self {
            tmp,
            target: target.to_path_buf(),
            armed: true,
        }
    }

    /// The temporary file's path (write here).
    pub fn temp_path(&self) -> &Path {
        &self.tmp
    }

    /// The final path.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Renames the temporary file onto the final name (replacing an existing file).
    /// On failure the temporary file is removed.
    pub fn commit(mut self) -> Result<PathBuf, OutputError> {
        std::fs::rename(&self.tmp, &self.target).map_err(|source| OutputError::Io {
            path: self.target.clone(),
            what: format!("renaming {} onto it", self.tmp.display()),
            source,
        })?;
        self.armed = false;
        Ok(std::mem::take(&mut self.target))
    }

    /// Gives up responsibility for the temporary file without renaming or removing it (for
    /// MPI ranks that share a file whose clean-up belongs to rank 0).
    pub fn release(mut self) {
        self.armed = false;
    }
}

impl Drop for TempFileGuard {
    fn drop(&mut self) {
        if self.armed {
            // Best effort: the file may never have been created.
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Removes whatever is at `path` (a file or a link, never a link's target); absent is fine.
pub fn remove_if_present(path: &Path) -> std::io::Result<()> {
    match std::fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(e),
        _ => Ok(()),
    }
}

/// Creates `path` exclusively for writing: whatever sits at that name (a stale temporary
/// file, or a link planted there) is removed first, never followed, and the file is created
/// with `O_EXCL` (so a link planted between the two steps makes this fail, not write through).
pub fn create_new(path: &Path) -> Result<File, OutputError> {
    let io_err = |what: &str, source| OutputError::Io {
        path: path.to_path_buf(),
        what: what.to_string(),
        source,
    };
    remove_if_present(path)
        .map_err(|e| io_err("removing a stale file at the temporary name", e))?;
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
        .map_err(|e| io_err("creating", e))
}

/// Writes `bytes` into a file created by [`create_new`], synced. On failure the file is
/// removed.
pub fn write_new(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let file = create_new(path)?;
    let r = (|| {
        let mut w = BufWriter::new(file);
        w.write_all(bytes)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_data()
    })();
    r.map_err(|source| {
        let _ = std::fs::remove_file(path);
        OutputError::Io {
            path: path.to_path_buf(),
            what: "writing".into(),
            source,
        }
    })
}

/// Writes a file atomically: `fill` writes the content into a buffered temporary file
/// (created by [`create_new`]), which is flushed, synced and renamed onto `path`. Returns
/// `path`. On failure nothing at `path` changes.
pub fn write_atomic<F>(path: &Path, fill: F) -> Result<PathBuf, OutputError>
where
    F: FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
{
    let guard = TempFileGuard::new(path);
    let io_err = |what: &str, source| OutputError::Io {
        path: guard.temp_path().to_path_buf(),
        what: what.to_string(),
        source,
    };
    let file = create_new(guard.temp_path())?;
    let mut w = BufWriter::new(file);
    fill(&mut w).map_err(|e| io_err("writing", e))?;
    let file = w
        .into_inner()
        .map_err(|e| io_err("flushing", e.into_error()))?;
    file.sync_data().map_err(|e| io_err("syncing", e))?;
    drop(file);
    guard.commit()
}

/// Writes `bytes` to `path` atomically.
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<PathBuf, OutputError> {
    write_atomic(path, |w| w.write_all(bytes))
}

/// Writes `value` as pretty-printed JSON (with a final newline) to `path` atomically.
pub fn write_json_atomic<T: serde::Serialize + ?Sized>(
    path: &Path,
    value: &T,
) -> Result<PathBuf, OutputError> {
    write_atomic(path, |w| {
        serde_json::to_writer_pretty(&mut *w, value)?;
        w.write_all(b"\n")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temp_names() {
        assert_eq!(
            temp_path(Path::new("out/run.h5")),
            PathBuf::from("out/run.h5.tmp")
        );
        assert_eq!(
            temp_path_keep_extension(Path::new("out/profile.png")),
            PathBuf::from("out/profile.tmp.png")
        );
        assert_eq!(
            temp_path_keep_extension(Path::new("noext")),
            PathBuf::from("noext.tmp")
        );
    }

    #[test]
    fn guard_removes_uncommitted_temp() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("a.json");
        let tmp;
        {
            let g = TempFileGuard::new(&target);
            tmp = g.temp_path().to_path_buf();
            std::fs::write(&tmp, b"partial").unwrap();
            assert!(tmp.exists());
        }
        assert!(!tmp.exists(), "temporary file must be removed on drop");
        assert!(!target.exists(), "no final file without commit");
        // Dropping a guard whose file never existed is fine.
        drop(TempFileGuard::new(&target));
    }

    #[test]
    fn guard_commit_renames() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("b.txt");
        std::fs::write(&target, b"old").unwrap();
        let g = TempFileGuard::new(&target);
        std::fs::write(g.temp_path(), b"new").unwrap();
        let tmp = g.temp_path().to_path_buf();
        assert_eq!(g.commit().unwrap(), target);
        assert!(!tmp.exists());
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
    }

    #[test]
    fn commit_of_missing_temp_is_an_error_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("c.txt");
        let err = TempFileGuard::new(&target).commit().unwrap_err();
        assert!(err.to_string().contains("c.txt"), "{err}");
        assert!(!target.exists());
    }

    #[test]
    fn write_atomic_success_and_failure() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("d.json");
        write_json_atomic(&target, &serde_json::json!({"k": [1, 2]})).unwrap();
        let text = std::fs::read_to_string(&target).unwrap();
        assert!(text.contains("\"k\""));
        assert!(!temp_path(&target).exists());

        let target2 = dir.path().join("e.txt");
        let err = write_atomic(&target2, |w| {
            w.write_all(b"half")?;
            Err(std::io::Error::other("simulated failure"))
        })
        .unwrap_err();
        assert!(err.to_string().contains("simulated failure"), "{err}");
        assert!(!target2.exists());
        assert!(!temp_path(&target2).exists());
    }

    #[test]
    fn a_link_planted_at_the_temporary_name_is_not_followed() {
        let dir = tempfile::tempdir().unwrap();
        let victim = dir.path().join("victim.txt");
        std::fs::write(&victim, b"precious").unwrap();
        let target = dir.path().join("g.csv");
        std::os::unix::fs::symlink(&victim, temp_path(&target)).unwrap();
        write_bytes_atomic(&target, b"new").unwrap();
        assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
        assert!(!temp_path(&target).exists());
    }

    #[test]
    fn write_into_missing_directory_fails_cleanly() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("no/such/dir/f.txt");
        let err = write_bytes_atomic(&target, b"x").unwrap_err();
        assert!(matches!(err, OutputError::Io { .. }));
        assert!(err.to_string().contains("f.txt.tmp"), "{err}");
    }
}

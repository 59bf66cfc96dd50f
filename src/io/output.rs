//! Output folders and atomic file writes.
//!
//! Every file is written to a temporary sibling and renamed into place, so that a
//! reader (or a crash) never sees a half-written file. An existing output folder is
//! refused unless the caller forces it, and even then only a folder that holds a
//! previous run (its `case.toml`) or nothing is cleared.

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically (temporary file in the same folder, then rename).
/// On failure the temporary is removed, the file at `path` is as it was, and the error
/// names the file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path.file_name().ok_or_else(|| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{}: no file name", path.display()),
        )
    })?;
    let tmp = dir.join(format!(".{}.tmp", name.to_string_lossy()));
    let written = (|| {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        fs::rename(&tmp, path)
    })();
    written.map_err(|e| {
        let _ = fs::remove_file(&tmp);
        io::Error::new(e.kind(), format!("cannot write {}: {e}", path.display()))
    })
}

/// Why an output folder could not be prepared.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("output folder {0} exists; pass --force to replace it or --out to choose another")]
    Exists(PathBuf),
    #[error(
        "output folder {0} exists and does not hold a ddpm run (no case.toml); not replacing it"
    )]
    Foreign(PathBuf),
    #[error("cannot prepare output folder {path}: {source}")]
    Io { path: PathBuf, source: io::Error },
}

/// Creates the output folder `dir`. An existing non-empty folder is an error unless
/// `force`, and with `force` it is cleared only if it holds a previous run.
pub fn prepare_folder(dir: &Path, force: bool) -> Result<(), OutputError> {
    let io_err = |source| OutputError::Io {
        path: dir.to_path_buf(),
        source,
    };
    if dir.exists() {
        let empty = fs::read_dir(dir).map_err(io_err)?.next().is_none();
        if !empty {
            if !force {
                return Err(OutputError::Exists(dir.to_path_buf()));
            }
            if !dir.join("case.toml").is_file() {
                return Err(OutputError::Foreign(dir.to_path_buf()));
            }
            fs::remove_dir_all(dir).map_err(io_err)?;
        }
    }
    fs::create_dir_all(dir).map_err(io_err)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn existing_folder_is_refused_and_foreign_folder_is_kept() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("run");
        prepare_folder(&dir, false).unwrap();
        fs::write(dir.join("notes.txt"), "mine").unwrap();
        assert!(matches!(
            prepare_folder(&dir, false),
            Err(OutputError::Exists(_))
        ));
        assert!(matches!(
            prepare_folder(&dir, true),
            Err(OutputError::Foreign(_))
        ));
        assert!(dir.join("notes.txt").exists());
        fs::write(dir.join("case.toml"), "").unwrap();
        prepare_folder(&dir, true).unwrap();
        assert!(!dir.join("notes.txt").exists());
    }

    #[test]
    fn atomic_write_leaves_no_temporary() {
        let tmp = tempfile::tempdir().unwrap();
        let p = tmp.path().join("a.json");
        write_atomic(&p, b"{}").unwrap();
        write_atomic(&p, b"{\"x\":1}").unwrap();
        assert_eq!(fs::read_to_string(&p).unwrap(), "{\"x\":1}");
        assert_eq!(fs::read_dir(tmp.path()).unwrap().count(), 1);
    }

    /// A write that fails (here: into a folder that is not there, and onto a path that
    /// is a folder) leaves no temporary behind and names the file.
    #[test]
    fn a_failed_write_names_the_file_and_leaves_no_temporary() {
        let tmp = tempfile::tempdir().unwrap();
        let missing = tmp.path().join("no-such-folder").join("a.json");
        let e = write_atomic(&missing, b"{}").unwrap_err();
        assert!(
            e.to_string().contains(&missing.display().to_string()),
            "{e}"
        );
        let folder = tmp.path().join("b.json");
        fs::create_dir(&folder).unwrap();
        fs::write(folder.join("x"), "x").unwrap();
        let e = write_atomic(&folder, b"{}").unwrap_err();
        assert!(e.to_string().contains("b.json"), "{e}");
        let left: Vec<_> = fs::read_dir(tmp.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(left, [std::ffi::OsString::from("b.json")], "{left:?}");
    }
}

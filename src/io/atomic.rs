//! Atomic file writes: the bytes go to a uniquely named temporary file in the target's folder
//! (`tempfile`), are flushed to disk (fsync), and the file is renamed over the target, so a
//! reader or an interrupted run never sees a half-written file and two writers never share a
//! temporary name.

use std::io::Write;
use std::path::Path;

/// Write `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Write `path` atomically from a writer callback.
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut std::io::BufWriter<&mut std::fs::File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut tmp = tempfile::Builder::new()
        .prefix(".sloshing-opt-")
        .suffix(".tmp")
        .tempfile_in(dir)?;
    {
        let mut w = std::io::BufWriter::new(tmp.as_file_mut());
        write(&mut w)?;
        w.flush()?;
    }
    keep_mode(tmp.as_file(), path)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// Write `value` as pretty-printed JSON to `path` atomically.
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> std::io::Result<()> {
    let text = serde_json::to_string_pretty(value).map_err(std::io::Error::other)?;
    write_atomic(path, text.as_bytes())
}

/// Give the new file the mode of the file it replaces, or rw-r--r-- for a new one (a
/// temporary file is created rw------- for privacy; results are meant to be read).
#[cfg(unix)]
fn keep_mode(f: &std::fs::File, target: &Path) -> std::io::Result<()> {
    use std::os::unix::fs::PermissionsExt;
    let mode = std::fs::metadata(target).map_or(0o644, |m| m.permissions().mode() & 0o7777);
    f.set_permissions(std::fs::Permissions::from_mode(mode))
}

#[cfg(not(unix))]
fn keep_mode(_: &std::fs::File, _: &Path) -> std::io::Result<()> {
    Ok(())
}

/// Check, before a long run produces anything to write, that `dir` could be created and
/// written: its nearest existing ancestor is a folder that takes a file. Nothing is created, so
/// a run refused later leaves no empty folder.
pub fn check_writable_dir(dir: &Path) -> std::io::Result<()> {
    let mut p = dir;
    loop {
        if p.exists() {
            if !p.is_dir() {
                return Err(std::io::Error::other(format!(
                    "{} is not a folder",
                    p.display()
                )));
            }
            tempfile::tempfile_in(p)?;
            return Ok(());
        }
        match p.parent() {
            Some(q) if !q.as_os_str().is_empty() => p = q,
            _ => p = Path::new("."),
        }
    }
}

/// Why `path` cannot be written as a file: it is a folder (bad input), or its folder cannot be
/// created or written (an I/O error).
pub enum Unwritable {
    /// the path names an existing folder
    IsDir,
    /// creating or writing in the folder failed
    Io(std::io::Error),
}

/// Check that `path` can be written as a file before a long run: not a folder, and its folder
/// could be created and written (nothing is created here).
pub fn check_writable_file(path: &Path) -> Result<(), Unwritable> {
    if path.is_dir() {
        return Err(Unwritable::IsDir);
    }
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    check_writable_dir(dir).map_err(Unwritable::Io)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_the_target_and_leaves_no_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1, "only the target is left");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
            assert_eq!(
                mode, 0o644,
                "results are readable, not rw------- like a temporary file"
            );
        }
    }

    #[test]
    fn a_failed_write_leaves_the_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        write_atomic(&p, b"old").unwrap();
        let e = write_atomic_with(&p, |w| {
            w.write_all(b"half")?;
            Err(std::io::Error::other("interrupted"))
        });
        assert!(e.is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}

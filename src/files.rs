//! Files: written so that nothing already saved is lost or half-written, checked before a
//! long run, read without trusting their size.

use std::io::Write;
use std::path::{Path, PathBuf};

/// Reads at most `max` bytes of `path`: a device such as /dev/zero never ends, and a
/// file larger than any real input is refused rather than filling the memory.
pub fn read_bounded(path: &Path, max: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let mut bytes = Vec::new();
    std::fs::File::open(path)?
        .take(max + 1)
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("expected at most {max} bytes, found more"),
        ));
    }
    Ok(bytes)
}

/// Writes `bytes` to a temporary file beside `path`, syncs it and renames it over `path`,
/// so a crash leaves either the old file or the new one, never a torn one.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let (_, tmp) = temp_beside(path)?;
    let result = (|| {
        if path.is_dir() {
            return Err(is_a_folder());
        }
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// The folder of `path` and the temporary file beside it that `write_atomic` writes first.
fn temp_beside(path: &Path) -> std::io::Result<(PathBuf, PathBuf)> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path.file_name().ok_or_else(|| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "expected a file name, found none",
        )
    })?;
    let tmp = dir.join(format!(
        ".{}.tmp{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    Ok((dir.to_path_buf(), tmp))
}

/// Checks, before a long computation, that [`write_atomic`] can write `path`: it names a
/// file (not a folder) in a folder that exists and takes a new file. Probes by creating and
/// removing the temporary file; an existing `path` is not touched.
pub fn check_writable(path: &Path) -> std::io::Result<()> {
    let (dir, tmp) = temp_beside(path)?;
    if path.is_dir() {
        return Err(is_a_folder());
    }
    if !dir.is_dir() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::NotFound,
            format!("no folder {}", dir.display()),
        ));
    }
    std::fs::File::create(&tmp)?;
    std::fs::remove_file(&tmp)
}

fn is_a_folder() -> std::io::Error {
    std::io::Error::new(
        std::io::ErrorKind::IsADirectory,
        "is a folder, expected a file name",
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounded_reads_refuse_what_is_longer() {
        let dir = std::env::temp_dir().join(format!("sorter-bounded-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("f.txt");
        std::fs::write(&p, b"12345").unwrap();
        assert_eq!(read_bounded(&p, 5).unwrap(), b"12345");
        let e = read_bounded(&p, 4).unwrap_err();
        assert_eq!(e.to_string(), "expected at most 4 bytes, found more");
        assert!(read_bounded(&dir.join("none"), 4).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn replaces_whole_file_and_leaves_no_temp() {
        let dir = std::env::temp_dir().join(format!("sorter-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.csv");
        write_atomic(&p, b"old").unwrap();
        write_atomic(&p, b"new contents").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new contents");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        // a missing folder fails and leaves nothing behind
        assert!(write_atomic(&dir.join("no/such/b.csv"), b"x").is_err());
        // the checks before a long run say the same, and leave nothing behind either
        assert!(check_writable(&p).is_ok());
        assert_eq!(std::fs::read(&p).unwrap(), b"new contents");
        let e = check_writable(&dir.join("no/such/b.csv")).unwrap_err();
        assert!(e.to_string().contains("no folder"), "{e}");
        let e = check_writable(&dir).unwrap_err();
        assert!(e.to_string().contains("is a folder"), "{e}");
        assert!(write_atomic(&dir, b"x").is_err());
        assert!(check_writable(Path::new("")).is_err());
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

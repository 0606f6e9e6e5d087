//! Files: written so that nothing already saved is lost or half-written, checked before a
//! long run, read without trusting their size. Only regular files are read or replaced: a
//! device, a FIFO, a socket, a folder or a symbolic link is refused with a [`FileError`]
//! before anything is opened, so a FIFO never blocks and `/dev/null` is never replaced.

use std::fs::{FileType, Metadata};
use std::io::Write;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Why a file could not be read or written; one line, to follow the file's name.
#[derive(Debug, Error)]
pub enum FileError {
    /// An input that is not a regular file (or a link to one).
    #[error("expected a regular file, found {0}")]
    NotRegularInput(Kind),
    /// An output path naming something other than a regular file.
    #[error("expected a regular file or a new path, found {0}")]
    NotRegularOutput(Kind),
    /// An output naming an existing file without write permission.
    #[error("expected a writable file or a new path, found a read-only file (mode {0:o})")]
    ReadOnly(u32),
    /// An input longer than its cap.
    #[error("expected at most {0} bytes, found more")]
    TooLong(u64),
    #[error("expected a file name, found none")]
    NoFileName,
    #[error("no folder {}", .0.display())]
    NoFolder(PathBuf),
    #[error("{0}")]
    Io(#[from] std::io::Error),
}

/// What a path names when it is not a regular file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Folder,
    SymbolicLink,
    Fifo,
    Socket,
    CharacterDevice,
    BlockDevice,
    Unknown,
}

impl Kind {
    fn of(t: FileType) -> Kind {
        #[cfg(unix)]
        {
            use std::os::unix::fs::FileTypeExt;
            if t.is_fifo() {
                return Kind::Fifo;
            }
            if t.is_socket() {
                return Kind::Socket;
            }
            if t.is_char_device() {
                return Kind::CharacterDevice;
            }
            if t.is_block_device() {
                return Kind::BlockDevice;
            }
        }
        if t.is_dir() {
            Kind::Folder
        } else if t.is_symlink() {
            Kind::SymbolicLink
        } else {
            Kind::Unknown
        }
    }
}

impl std::fmt::Display for Kind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Kind::Folder => "a folder",
            Kind::SymbolicLink => "a symbolic link",
            Kind::Fifo => "a FIFO",
            Kind::Socket => "a socket",
            Kind::CharacterDevice => "a character device",
            Kind::BlockDevice => "a block device",
            Kind::Unknown => "something that is not a file",
        })
    }
}

/// Reads at most `max` bytes of `path`, which must be a regular file (or a link to one):
/// a FIFO would block and a device such as /dev/zero never ends; a file larger than any
/// real input is refused rather than filling the memory.
pub fn read_bounded(path: &Path, max: u64) -> Result<Vec<u8>, FileError> {
    use std::io::Read;
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(FileError::NotRegularInput(Kind::of(meta.file_type())));
    }
    // room for the file's size as it stands, so that a text of 77 MiB does not grow into
    // a buffer of 128 MiB; a file that grows while it is read still ends at `max`
    let mut bytes = Vec::with_capacity(usize::try_from(meta.len().min(max + 1)).unwrap_or(0));
    std::fs::File::open(path)?
        .take(max + 1)
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max {
        return Err(FileError::TooLong(max));
    }
    Ok(bytes)
}

/// Where the first byte that is not UTF-8 stands in a file: its line and column (1-based,
/// the column in characters), its offset from the file's start, and the byte.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NotUtf8 {
    pub line: usize,
    pub col: usize,
    pub offset: usize,
    pub byte: u8,
}

impl std::fmt::Display for NotUtf8 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "expected UTF-8 text, found the byte 0x{:02X} (at byte {} of the file)",
            self.byte, self.offset
        )
    }
}

/// `bytes` as text, or where its first byte that is not UTF-8 stands.
pub fn utf8_text(bytes: Vec<u8>) -> Result<String, NotUtf8> {
    String::from_utf8(bytes).map_err(|e| {
        let offset = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        // the part before is valid UTF-8 by definition of `valid_up_to`
        let before = std::str::from_utf8(&bytes[..offset]).unwrap_or_default();
        let line_start = before.rfind('\n').map_or(0, |nl| nl + 1);
        NotUtf8 {
            line: before.matches('\n').count() + 1,
            col: before[line_start..].chars().count() + 1,
            offset,
            byte: bytes[offset],
        }
    })
}

/// Checks that `path` may be replaced: it is a new path, or a regular file (not a link)
/// that is not read-only. The mode bits are checked here, since a rename replaces a
/// read-only file and root may open one for writing.
pub fn check_replaceable(path: &Path) -> Result<(), FileError> {
    match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(e.into()),
        Ok(meta) => replaceable(&meta),
    }
}

fn replaceable(meta: &Metadata) -> Result<(), FileError> {
    if !meta.file_type().is_file() {
        return Err(FileError::NotRegularOutput(Kind::of(meta.file_type())));
    }
    if meta.permissions().readonly() {
        return Err(FileError::ReadOnly(mode(meta)));
    }
    Ok(())
}

#[cfg(unix)]
fn mode(meta: &Metadata) -> u32 {
    use std::os::unix::fs::PermissionsExt;
    meta.permissions().mode() & 0o7777
}

#[cfg(not(unix))]
fn mode(_: &Metadata) -> u32 {
    0o444
}

/// Whether `a` and `b` name the same file: the same inode when both exist (hard and
/// symbolic links included), else the same canonical folder and name.
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    if let (Ok(x), Ok(y)) = (std::fs::metadata(a), std::fs::metadata(b)) {
        use std::os::unix::fs::MetadataExt;
        return (x.dev(), x.ino()) == (y.dev(), y.ino());
    }
    let canonical = |p: &Path| {
        let (dir, _) = temp_beside(p).ok()?;
        Some(dir.canonicalize().ok()?.join(p.file_name()?))
    };
    canonical(a).is_some_and(|c| Some(c) == canonical(b))
}

/// Writes `bytes` to a temporary file beside `path`, syncs it and renames it over `path`,
/// so a crash leaves either the old file or the new one, never a torn one. Only a new path
/// or a regular file is replaced (checked again just before the rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    write_atomic_mode(path, None, |out| out.write_all(bytes))
}

/// [`write_atomic`] of the bytes `write` writes (through a buffer) into the temporary
/// file, so that a long text need never be held whole: when `write` fails, nothing is
/// renamed and the temporary file is removed.
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), FileError> {
    write_atomic_mode(path, None, write)
}

/// [`write_atomic`] for a secret (a host key): the file is readable by its owner only
/// (mode 0600) from its first byte.
pub fn write_private(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    write_atomic_mode(path, Some(0o600), |out| out.write_all(bytes))
}

/// A lock per temporary file: two threads of this process writing one file (two SSH
/// sessions of one visitor autosaving) take turns, so that neither writes into the
/// other's temporary file.
fn lock_for(tmp: &Path) -> std::sync::Arc<std::sync::Mutex<()>> {
    use std::collections::HashMap;
    use std::sync::{Arc, Mutex, OnceLock};
    static LOCKS: OnceLock<Mutex<HashMap<PathBuf, Arc<Mutex<()>>>>> = OnceLock::new();
    let mut locks = LOCKS
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(|e| e.into_inner());
    Arc::clone(locks.entry(tmp.to_path_buf()).or_default())
}

fn write_atomic_mode(
    path: &Path,
    mode: Option<u32>,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), FileError> {
    check_replaceable(path)?;
    let (_, tmp) = temp_beside(path)?;
    let lock = lock_for(&tmp);
    let _turn = lock.lock().unwrap_or_else(|e| e.into_inner());
    let result = (|| {
        // a stale temporary file (a killed save) goes first: the new one is made afresh,
        // with its mode from the start
        let _ = std::fs::remove_file(&tmp);
        let mut options = std::fs::OpenOptions::new();
        options.write(true).create_new(true);
        #[cfg(unix)]
        if let Some(mode) = mode {
            use std::os::unix::fs::OpenOptionsExt;
            options.mode(mode);
        }
        #[cfg(not(unix))]
        let _ = mode;
        let mut f = options.open(&tmp)?;
        let mut buffered = std::io::BufWriter::with_capacity(1 << 16, &mut f);
        write(&mut buffered)?;
        buffered.flush()?;
        drop(buffered);
        f.sync_all()?;
        check_replaceable(path)?;
        std::fs::rename(&tmp, path)?;
        remove_orphans(path);
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// A temporary file of a save that died before its rename is left beside the file; older
/// than this it is stale whoever wrote it, since no save writes for an hour.
const ORPHAN_AGE: std::time::Duration = std::time::Duration::from_secs(3600);

/// Removes the temporary files that writes of `path` by dead processes left beside it
/// (`.NAME.tmpPID`): those whose process no longer runs, or that are older than
/// [`ORPHAN_AGE`]. Only `path`'s own temporary files are considered, never another
/// file's, and a failure to remove one is no reason to fail the save that was written.
fn remove_orphans(path: &Path) {
    let (Ok((dir, _)), Some(name)) = (temp_beside(path), path.file_name()) else {
        return;
    };
    let prefix = format!(".{}.tmp", name.to_string_lossy());
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return;
    };
    for entry in entries.flatten() {
        let file = entry.file_name();
        let Some(pid) = (file.to_str())
            .and_then(|f| f.strip_prefix(&prefix))
            .filter(|pid| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()))
            .and_then(|pid| pid.parse::<u32>().ok())
        else {
            continue;
        };
        let old = (entry.metadata().ok())
            .and_then(|m| m.modified().ok())
            .and_then(|t| t.elapsed().ok())
            .is_some_and(|age| age > ORPHAN_AGE);
        if pid != std::process::id() && (old || !process_runs(pid)) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// Whether process `pid` runs. Where the system does not say (no `/proc`), every process
/// is taken to run, so that only age removes a temporary file.
fn process_runs(pid: u32) -> bool {
    let proc = Path::new("/proc");
    !proc.join("self").exists() || proc.join(pid.to_string()).exists()
}

/// The folder of `path` and the temporary file beside it that `write_atomic` writes first.
fn temp_beside(path: &Path) -> Result<(PathBuf, PathBuf), FileError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path.file_name().ok_or(FileError::NoFileName)?;
    let tmp = dir.join(format!(
        ".{}.tmp{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    Ok((dir.to_path_buf(), tmp))
}

/// Checks, before a long computation, that [`write_atomic`] can write `path`: it may be
/// replaced ([`check_replaceable`]) and its folder exists and takes a new file. Probes by
/// creating and removing the temporary file; an existing `path` is not touched.
pub fn check_writable(path: &Path) -> Result<(), FileError> {
    check_replaceable(path)?;
    let (dir, tmp) = temp_beside(path)?;
    if !dir.is_dir() {
        return Err(FileError::NoFolder(dir));
    }
    std::fs::File::create(&tmp)?;
    std::fs::remove_file(&tmp)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_first_byte_that_is_not_utf8_is_placed() {
        assert_eq!(super::utf8_text(b"ok\n".to_vec()).unwrap(), "ok\n");
        let e = super::utf8_text(b"one\nt\xc3\xa9o \xff\n".to_vec()).unwrap_err();
        assert_eq!((e.line, e.col, e.offset, e.byte), (2, 5, 9, 0xff));
        assert_eq!(
            e.to_string(),
            "expected UTF-8 text, found the byte 0xFF (at byte 9 of the file)"
        );
        // a sequence cut short at the end
        let e = super::utf8_text(b"\xc3".to_vec()).unwrap_err();
        assert_eq!((e.line, e.col, e.offset, e.byte), (1, 1, 0, 0xc3));
    }

    use super::*;

    /// A folder of this test's own (`name`), created.
    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("sorter-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn threads_writing_one_file_take_turns() {
        let dir = scratch("turns");
        let p = dir.join("autosave.toml");
        let texts: Vec<Vec<u8>> = (0..6u8).map(|i| vec![b'a' + i; 200_000]).collect();
        std::thread::scope(|s| {
            for t in &texts {
                let p = &p;
                s.spawn(move || {
                    for _ in 0..10 {
                        write_atomic(p, t).expect("every write succeeds");
                    }
                });
            }
        });
        let last = std::fs::read(&p).unwrap();
        assert!(texts.contains(&last), "a torn file");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bounded_reads_refuse_what_is_longer() {
        let dir = scratch("bounded");
        let p = dir.join("f.txt");
        std::fs::write(&p, b"12345").unwrap();
        assert_eq!(read_bounded(&p, 5).unwrap(), b"12345");
        let e = read_bounded(&p, 4).unwrap_err();
        assert_eq!(e.to_string(), "expected at most 4 bytes, found more");
        assert!(read_bounded(&dir.join("none"), 4).is_err());
        let e = read_bounded(&dir, 4).unwrap_err();
        assert_eq!(e.to_string(), "expected a regular file, found a folder");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn replaces_whole_file_and_leaves_no_temp() {
        let dir = scratch("atomic");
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
        assert!(e.to_string().contains("found a folder"), "{e}");
        assert!(write_atomic(&dir, b"x").is_err());
        assert!(check_writable(Path::new("")).is_err());
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn a_save_removes_its_own_orphans_and_no_one_elses() {
        let dir = scratch("orphans");
        let p = dir.join("s.toml");
        // a process that ran and ended leaves a PID no process has any more
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let dead = child.id();
        child.wait().unwrap();
        let orphan = dir.join(format!(".s.toml.tmp{dead}"));
        let other = dir.join(format!(".t.toml.tmp{dead}"));
        let not_ours = dir.join(format!(".s.toml.tmp{dead}x"));
        for f in [&orphan, &other, &not_ours] {
            std::fs::write(f, b"torn").unwrap();
        }
        // the parent of this process runs, so its temporary file stays
        let parent = std::os::unix::process::parent_id();
        let running = dir.join(format!(".s.toml.tmp{parent}"));
        std::fs::write(&running, b"being written").unwrap();
        write_atomic(&p, b"saved").unwrap();
        assert!(!orphan.exists(), "the dead process's temporary file stays");
        assert!(running.exists() && other.exists() && not_ours.exists());
        assert_eq!(std::fs::read(&p).unwrap(), b"saved");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn devices_links_and_read_only_files_are_never_replaced() {
        let dir = scratch("kinds");
        // only checked, never written: a failure here must not replace the real devices
        for dev in ["/dev/null", "/dev/full"] {
            let e = check_writable(Path::new(dev)).unwrap_err();
            assert_eq!(
                e.to_string(),
                "expected a regular file or a new path, found a character device"
            );
            let e = read_bounded(Path::new(dev), 4).unwrap_err();
            assert_eq!(
                e.to_string(),
                "expected a regular file, found a character device"
            );
        }
        let target = dir.join("target");
        std::fs::write(&target, b"kept").unwrap();
        let link = dir.join("link");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        let e = write_atomic(&link, b"new").unwrap_err();
        assert_eq!(
            e.to_string(),
            "expected a regular file or a new path, found a symbolic link"
        );
        assert!(std::fs::symlink_metadata(&link).unwrap().is_symlink());
        // a link to a regular file is a fine input
        assert_eq!(read_bounded(&link, 4).unwrap(), b"kept");
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&target, std::fs::Permissions::from_mode(0o444)).unwrap();
        let e = write_atomic(&target, b"new").unwrap_err();
        assert_eq!(
            e.to_string(),
            "expected a writable file or a new path, found a read-only file (mode 444)"
        );
        assert!(check_writable(&target).is_err());
        assert_eq!(std::fs::read(&target).unwrap(), b"kept");
        // the same file by other names
        assert!(same_file(&target, &link));
        assert!(same_file(&target, &dir.join("./target")));
        assert!(same_file(
            &dir.join("new"),
            &dir.join("../").join(dir.file_name().unwrap()).join("new")
        ));
        assert!(!same_file(&target, &dir.join("new")));
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 2);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

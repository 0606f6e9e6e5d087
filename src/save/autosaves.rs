//! The app's autosaves: one file per app session in `saves/autosave/`, named by the time
//! the session started (`20261224-221503.toml`, UTC), so that a new session never writes
//! over an earlier one. The newest [`KEEP`] are kept; older ones are pruned. Also the
//! listing of a folder of saves (each with its episode and age) and the quick check that a
//! file is a session file at all, both read from the file's first lines without loading it.

use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

/// The folder of the app's autosaves.
pub const DIR: &str = "saves/autosave";
/// Autosaves kept: the newest ten sessions (pruning removes the older ones).
pub const KEEP: usize = 10;
/// Lines read at most to find a save's episode (it is in the `[progress]` table, some
/// fifty lines in; the layout before it is a few dozen).
const PEEK_LINES: usize = 5000;

/// A session file as a list shows it: where it is, the episode in progress and when it was
/// last written.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Summary {
    pub path: PathBuf,
    /// Episodes finished (the one in progress is this plus one).
    pub episode: u32,
    pub modified: Option<SystemTime>,
}

/// A file that is not a session file (or cannot be read as one).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "{file}: not a saved session ({why}); session files are what `s` in the app or `sorter run --save` writes"
)]
pub struct NotASession {
    pub file: String,
    pub why: String,
}

/// The file name of a session started at `start`: its UTC time, to the second, as the
/// connection log of `sorter serve` writes it (`2026-12-24T22:15:03`) without the
/// separators that do not belong in a file name.
pub fn stamp(start: SystemTime) -> String {
    let secs = start
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let utc = crate::serve::log::utc(secs, 0);
    let digits: String = utc.chars().filter(char::is_ascii_digit).collect();
    format!("{}-{}", &digits[..8], &digits[8..14])
}

/// The autosave of a session started at `start`, in `dir`, reserved: created empty with a
/// name no other file there has (`-2`, `-3` after the time when sessions start in the same
/// second), so that two sessions started together cannot pick the same name. When the
/// folder cannot be written, the name alone (the autosave then fails with the reason).
pub fn reserve(dir: &Path, start: SystemTime) -> PathBuf {
    let stamp = stamp(start);
    let _ = std::fs::create_dir_all(dir);
    let mut path = dir.join(format!("{stamp}.toml"));
    for n in 2.. {
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
        {
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                path = dir.join(format!("{stamp}-{n}.toml"));
            }
            _ => break,
        }
    }
    path
}

/// Removes a reserved autosave that was never written (it is still empty): a session that
/// did nothing leaves no file.
pub fn release(path: &Path) {
    if std::fs::metadata(path).is_ok_and(|m| m.is_file() && m.len() == 0) {
        let _ = std::fs::remove_file(path);
    }
}

/// Whether `path` is in a folder named `autosave` (as the files of [`DIR`] are, however
/// the folder of saves was named on the command line).
pub fn in_autosave_folder(path: &Path) -> bool {
    path.parent()
        .and_then(Path::file_name)
        .is_some_and(|d| d == "autosave")
}

/// The session files in `dir` (`*.toml`), by name: for the autosaves, oldest first.
fn toml_files(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml") && p.is_file())
        .collect();
    files.sort();
    Ok(files)
}

/// Removes the autosaves in `dir` beyond the newest `keep` (by when they were last
/// written, so that a resumed session's file counts as new); returns how many went. A
/// missing folder has nothing to prune.
pub fn prune(dir: &Path, keep: usize) -> std::io::Result<usize> {
    let files = match toml_files(dir) {
        Ok(files) => files,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(0),
        Err(e) => return Err(e),
    };
    let mut dated: Vec<(Option<SystemTime>, PathBuf)> = files
        .into_iter()
        .map(|p| (std::fs::metadata(&p).and_then(|m| m.modified()).ok(), p))
        .collect();
    dated.sort();
    let extra = dated.len().saturating_sub(keep);
    for (_, old) in &dated[..extra] {
        std::fs::remove_file(old)?;
    }
    Ok(extra)
}

/// The most recently written autosave in `dir` that reads as a session file, if any.
pub fn latest(dir: &Path) -> Option<Summary> {
    let files = toml_files(dir).ok()?;
    files
        .iter()
        .filter_map(|p| summary(p).ok())
        .max_by(|a, b| a.modified.cmp(&b.modified).then(a.path.cmp(&b.path)))
}

/// The saves a folder offers (`--load FOLDER`): its session files and those of its
/// `autosave/` folder, newest first; files that are not sessions are left out.
pub fn listing(folder: &Path) -> std::io::Result<Vec<Summary>> {
    let mut files = toml_files(folder)?;
    if let Ok(autosaves) = toml_files(&folder.join("autosave")) {
        files.extend(autosaves);
    }
    let mut saves: Vec<Summary> = files.iter().filter_map(|p| summary(p).ok()).collect();
    saves.sort_by(|a, b| b.modified.cmp(&a.modified).then(a.path.cmp(&b.path)));
    Ok(saves)
}

/// A session file's episode and time, read from its first lines; a file that does not
/// start as a session file does (`format_version = ...`) is refused by name.
pub fn summary(path: &Path) -> Result<Summary, NotASession> {
    let fail = |why: String| NotASession {
        file: path.display().to_string(),
        why,
    };
    let file = std::fs::File::open(path).map_err(|e| fail(format!("cannot read it: {e}")))?;
    let modified = file.metadata().and_then(|m| m.modified()).ok();
    let mut lines = utf8_lines(std::io::BufReader::new(file)).take(PEEK_LINES);
    let first = match lines.next() {
        Some(line) => line.map_err(fail)?,
        None => return Err(fail("it is empty".into())),
    };
    if !first.starts_with("format_version") {
        return Err(fail(format!(
            "its first line is `{}`, not `format_version = {}`",
            crate::escape::echo(first.trim()),
            crate::agent::FORMAT_VERSION
        )));
    }
    let mut in_progress = false;
    for line in lines {
        let line = line.map_err(fail)?;
        if line.starts_with('[') {
            in_progress = line.trim() == "[progress]";
        } else if in_progress && let Some(value) = line.strip_prefix("episode = ") {
            let episode = value
                .trim()
                .parse()
                .map_err(|_| fail(format!("progress.episode is `{}`", value.trim())))?;
            return Ok(Summary {
                path: path.to_path_buf(),
                episode,
                modified,
            });
        }
    }
    Err(fail("it has no [progress] table with an episode".into()))
}

/// The lines of `reader`, each as text or, for the first that is not UTF-8 (or cannot be
/// read), why, naming the line, the column and the byte's offset in the file.
fn utf8_lines(mut reader: impl BufRead) -> impl Iterator<Item = Result<String, String>> {
    let (mut number, mut offset, mut failed) = (0usize, 0usize, false);
    std::iter::from_fn(move || {
        if failed {
            return None;
        }
        let mut bytes = Vec::new();
        let read = match reader.read_until(b'\n', &mut bytes) {
            Ok(0) => return None,
            Ok(n) => n,
            Err(e) => {
                failed = true;
                return Some(Err(format!("cannot read it: {e}")));
            }
        };
        number += 1;
        let start = offset;
        offset += read;
        // as `BufRead::lines`: without its newline, and a carriage return before it
        if bytes.last() == Some(&b'\n') {
            bytes.pop();
            if bytes.last() == Some(&b'\r') {
                bytes.pop();
            }
        }
        Some(crate::files::utf8_text(bytes).map_err(|e| {
            failed = true;
            format!(
                "it is not UTF-8 text: line {number}, column {}, the byte 0x{:02X} at byte {} of the file",
                e.col,
                e.byte,
                start + e.offset
            )
        }))
    })
}

/// How long ago `then` was, in the largest whole unit: `just now`, `5 min ago`, `3 h ago`,
/// `2 days ago`.
pub fn age(then: Option<SystemTime>, now: SystemTime) -> String {
    let Some(then) = then else {
        return "age unknown".into();
    };
    let secs = now.duration_since(then).unwrap_or(Duration::ZERO).as_secs();
    match secs {
        0..60 => "just now".into(),
        60..3600 => format!("{} min ago", secs / 60),
        3600..86_400 => format!("{} h ago", secs / 3600),
        _ if secs < 2 * 86_400 => "1 day ago".into(),
        _ => format!("{} days ago", secs / 86_400),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stamp_is_the_utc_time_to_the_second() {
        let at = |s: u64| SystemTime::UNIX_EPOCH + Duration::from_secs(s);
        assert_eq!(stamp(at(0)), "19700101-000000");
        // 2026-12-24 22:15:03 UTC
        assert_eq!(stamp(at(1_798_150_503)), "20261224-221503");
        // a leap day
        assert_eq!(stamp(at(951_782_400)), "20000229-000000");
    }

    #[test]
    fn ages_read_in_the_largest_whole_unit() {
        let now = SystemTime::UNIX_EPOCH + Duration::from_secs(1_000_000);
        let ago = |s: u64| age(Some(now - Duration::from_secs(s)), now);
        assert_eq!(ago(5), "just now");
        assert_eq!(ago(300), "5 min ago");
        assert_eq!(ago(3 * 3600 + 5), "3 h ago");
        assert_eq!(ago(86_400 + 7), "1 day ago");
        assert_eq!(ago(5 * 86_400), "5 days ago");
        assert_eq!(age(None, now), "age unknown");
    }

    fn folder(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("sorter-autosaves-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn pruning_keeps_the_newest_and_names_never_collide() {
        let dir = folder("prune");
        let start = SystemTime::UNIX_EPOCH + Duration::from_secs(1_798_150_503);
        let made: Vec<PathBuf> = (0..4u64)
            .map(|i| reserve(&dir, start + Duration::from_secs(i / 2)))
            .collect();
        let names: Vec<String> = made
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(
            names,
            [
                "20261224-221503.toml",
                "20261224-221503-2.toml",
                "20261224-221504.toml",
                "20261224-221504-2.toml"
            ]
        );
        // the first session was resumed and written last: it is the newest
        for (p, minutes) in made.iter().zip([40, 10, 20, 30]) {
            let file = std::fs::File::create(p).unwrap();
            file.set_modified(start + Duration::from_secs(60 * minutes))
                .unwrap();
        }
        std::fs::write(dir.join("notes.txt"), "kept").unwrap();
        assert_eq!(prune(&dir, 2).unwrap(), 2);
        let left: Vec<PathBuf> = toml_files(&dir).unwrap();
        assert_eq!(left, [made[0].clone(), made[3].clone()]);
        assert!(
            dir.join("notes.txt").exists(),
            "only session files are pruned"
        );
        assert_eq!(prune(&dir.join("none"), 2).unwrap(), 0);
        // a reserved file never written goes; a written one stays
        let unused = reserve(&dir, start);
        release(&unused);
        assert!(!unused.exists());
        std::fs::write(&made[3], "format_version = 1\n").unwrap();
        release(&made[3]);
        assert!(made[3].exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_summary_reads_the_episode_and_refuses_other_files() {
        let dir = folder("summary");
        let session = dir.join("s.toml");
        std::fs::write(
            &session,
            "format_version = 1\nlayout = \"\"\"\n[[positions]]\nname = \"P1\"\n\"\"\"\n\n[config]\nagent = \"IF\"\n\n[progress]\nepisode = 109\ntrain_until = 6\n",
        )
        .unwrap();
        assert_eq!(summary(&session).unwrap().episode, 109);
        let cargo = dir.join("Cargo.toml");
        std::fs::write(&cargo, "[package]\nname = \"x\"\n").unwrap();
        let e = summary(&cargo).unwrap_err();
        assert!(
            e.to_string()
                .ends_with("Cargo.toml: not a saved session (its first line is `[package]`, not `format_version = 2`); session files are what `s` in the app or `sorter run --save` writes"),
            "{e}"
        );
        let listed = listing(&dir).unwrap();
        assert_eq!(listed.len(), 1, "Cargo.toml is not listed");
        assert_eq!(listed[0].path, session);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

//! Saved sessions: `saves/NAME.toml`, a versioned TOML file holding everything a session
//! needs to go on exactly where it stopped (the room, the config, where every random stream
//! stands, D_pi and D_Phi, the learned MLNs in Alchemy syntax, both Q-tables, the episode
//! history and the episode in progress). Saving then loading then saving gives the same
//! bytes; a session resumed and run on gives the same CSV as one never stopped. The
//! file's shape and its conversion belong to the session (`agent::SessionFile`); this
//! module reads and writes the text, and says where in it a refusal stands.

pub mod autosaves;

use crate::agent::{Session, SessionFile};
use crate::domain::Layout;
use crate::files::FileError;
use std::path::Path;

/// Largest session file read, and so written (`write` refuses a longer text): a session's
/// replays and history are bounded (`SessionConfig::max_memory`), and what else grows is
/// the Q-tables, a line per state met.
pub const MAX_SAVE_BYTES: u64 = 256 << 20;
/// Where the app saves by default and autosaves.
pub const SAVES_DIR: &str = "saves";
pub const AUTOSAVE: &str = "saves/autosave.toml";

/// A session file that could not be read: `file:line: key: what was expected`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}{}: {message}", line.map_or(String::new(), |l| format!(":{l}")))]
pub struct SaveError {
    pub file: String,
    /// 1-based, when the place is known.
    pub line: Option<usize>,
    pub message: String,
}

/// The session as the text of a session file, every list one entry to a line (so that
/// each line of the history, of a Q-table and of a replay has its own line number).
pub fn to_toml(session: &Session) -> String {
    // the file's parts are let go before the text is written out: they and the buffer
    // and the text, each some the size of the text, are never held all at once
    let buffer = buffer_of(&session.to_file());
    text_of(&buffer)
}

/// The text `toml::to_string_pretty` gives, as `to_toml` writes it.
#[cfg(test)]
fn pretty(file: &SessionFile) -> String {
    text_of(&buffer_of(file))
}

/// The file in `toml`'s pretty buffer, to be written out by its `Display`, which writes
/// the text in one pass: `toml::to_string_pretty` instead inserts each table's header into
/// the text written so far, which moves the rest of the text once a table (5 of the 6 s
/// of saving a session with 8,600 replays, `perf record` of `sorter run --load x.toml
/// --episodes 0 --save y.toml`).
fn buffer_of(file: &SessionFile) -> toml::ser::Buffer {
    use serde::Serialize;
    let mut buffer = toml::ser::Buffer::new();
    file.serialize(toml::ser::Serializer::pretty(&mut buffer))
        .expect("a session file is plain TOML");
    buffer
}

/// The buffer's text in a string of its exact length (counted first), so that the text
/// is never copied into a string twice its size as it grows.
fn text_of(buffer: &toml::ser::Buffer) -> String {
    use std::fmt::Write;
    struct Count(usize);
    impl Write for Count {
        fn write_str(&mut self, s: &str) -> std::fmt::Result {
            self.0 += s.len();
            Ok(())
        }
    }
    let mut count = Count(0);
    write!(count, "{buffer}").expect("counting takes any text");
    let mut text = String::with_capacity(count.0);
    write!(text, "{buffer}").expect("a String takes any text");
    text
}

/// Writes the session to `path` atomically (temp file, fsync, rename): an interrupted save
/// leaves the previous file as it was.
pub fn save(path: &Path, session: &Session) -> Result<(), FileError> {
    if let Some(why) = session.unsavable() {
        return Err(FileError::Io(std::io::Error::other(why)));
    }
    write(path, &to_toml(session))
}

/// Writes a session file's text as `save` does, creating its folder (`saves/`) if need be;
/// a text longer than a load reads is refused and nothing is written.
pub fn write(path: &Path, text: &str) -> Result<(), FileError> {
    write_within(path, text, MAX_SAVE_BYTES)
}

/// `write` with the longest text `max` (the tests lower it).
pub fn write_within(path: &Path, text: &str, max: u64) -> Result<(), FileError> {
    if text.len() as u64 > max {
        return Err(FileError::Io(std::io::Error::other(format!(
            "the session's text is {} bytes, over the {max} a load reads: nothing was written",
            text.len()
        ))));
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    crate::files::write_atomic(path, text.as_bytes())
}

/// The session a file's text describes; `file` names it in errors.
pub fn from_toml(text: &str, file: &str) -> Result<Session, SaveError> {
    // what the file holds is echoed escaped (an ESC in a save cannot clear the terminal)
    // and cut (a value of 100,000 characters is shown by its first 120 and its length)
    let fail = |line: Option<usize>, message: String| SaveError {
        file: file.to_string(),
        line,
        message: crate::escape::shorten(&crate::escape::escape_controls(&message)),
    };
    let f: SessionFile = toml::from_str(text).map_err(|e| {
        let line = e.span().map(|s| text[..s.start].matches('\n').count() + 1);
        fail(line, e.message().trim().to_string())
    })?;
    let layout = Layout::from_toml(&f.layout, &format!("{file}: layout"))
        .map_err(|e| fail(line_of(text, "layout"), format!("layout: {e}")))?;
    Session::from_file(&f, layout).map_err(|e| fail(line_of(text, &e.key), e.to_string()))
}

/// Reads a session file.
pub fn load(path: &Path) -> Result<Session, SaveError> {
    let file = path.display().to_string();
    let bytes = crate::files::read_bounded(path, MAX_SAVE_BYTES).map_err(|e| SaveError {
        file: file.clone(),
        line: None,
        message: format!("cannot read the session: {e}"),
    })?;
    let text = crate::files::utf8_text(bytes).map_err(|e| SaveError {
        file: file.clone(),
        line: Some(e.line),
        message: format!(
            "column {}: expected a session file in UTF-8 text, found the byte 0x{:02X} (at byte {} of the file)",
            e.col, e.byte, e.offset
        ),
    })?;
    from_toml(&text, &file)
}

/// The line of a dotted key path (`data.pi[2].state.colours`) in a file as `toml` writes
/// it: each `name[i]` is the (i+1)-th `[[prefix.name]]` header after the parent, each
/// other segment the next `name =` line or `[prefix.name]` header.
fn line_of(text: &str, key: &str) -> Option<usize> {
    let lines: Vec<&str> = text.lines().collect();
    let mut at = 0;
    let mut prefix = String::new();
    for seg in key.split('.') {
        let (name, index) = match seg.split_once('[') {
            Some((n, rest)) => (n, rest.trim_end_matches(']').parse::<usize>().ok()),
            None => (seg, None),
        };
        let path = if prefix.is_empty() {
            name.to_string()
        } else {
            format!("{prefix}.{name}")
        };
        let found = match index {
            Some(i) => {
                let header = format!("[[{path}]]");
                (at..lines.len())
                    .filter(|&l| lines[l].trim() == header)
                    .nth(i)
                    .or_else(|| array_entry(&lines, at, name, i))
            }
            None => {
                let header = format!("[{path}]");
                (at..lines.len()).find(|&l| {
                    let t = lines[l].trim_start();
                    t == header
                        || t.strip_prefix(name)
                            .is_some_and(|r| r.trim_start().starts_with('='))
                })
            }
        }?;
        at = found;
        prefix = path;
    }
    Some(at + 1)
}

/// The line of entry `i` of the array `name = [` at or after line `at`: written one entry
/// to a line after its opening line (or all on that line when it has one entry).
fn array_entry(lines: &[&str], at: usize, name: &str, i: usize) -> Option<usize> {
    let open = (at..lines.len()).find(|&l| {
        lines[l]
            .trim_start()
            .strip_prefix(name)
            .is_some_and(|r| r.trim_start().starts_with('='))
    })?;
    if lines[open].trim_end().ends_with('[') {
        Some(open + 1 + i).filter(|&l| l < lines.len())
    } else {
        Some(open)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::{AgentKind, SessionConfig};
    use crate::domain::StartMode;

    #[test]
    fn the_text_in_one_pass_is_the_tomls_pretty_text() {
        for (agent, episodes) in [
            (AgentKind::If, 40),
            (AgentKind::Q, 30),
            (AgentKind::Phi, 12),
        ] {
            let mut config = SessionConfig::new(Layout::classic(), agent, StartMode::Random, 3);
            config.teacher = crate::instruct::TeacherKind::Noisy(0.3);
            let s = crate::experiment::run(config, episodes, &mut |_, _| {}).unwrap();
            let file = s.to_file();
            assert_eq!(
                pretty(&file),
                toml::to_string_pretty(&file).unwrap(),
                "{agent}"
            );
        }
    }
}

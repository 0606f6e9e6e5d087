//! Saved sessions: `saves/NAME.toml`, a versioned TOML file holding everything a session
//! needs to go on exactly where it stopped (the room, the config, where every random stream
//! stands, D_pi and D_Phi, the learned MLNs in Alchemy syntax, both Q-tables, the episode
//! history and the episode in progress). Saving then loading then saving gives the same
//! bytes; a session resumed and run on gives the same CSV as one never stopped. The
//! file's shape and its conversion belong to the session (`agent::SessionFile`); this
//! module reads and writes the text, and says where in it a refusal stands.

pub mod autosaves;
mod bulk;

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
    let mut text = Vec::new();
    // a Vec takes any bytes, and the text is the TOML writer's and the session's lines
    let _ = write_session(&mut text, session);
    String::from_utf8(text).unwrap_or_else(|e| String::from_utf8_lossy(e.as_bytes()).into_owned())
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

/// The one entry a bulky list is given in the text made without it, to mark its place.
const PLACE: &str = "\u{1}bulk";

/// Whether the TOML writer writes `s` as it is between double quotes (its first choice):
/// it has no quote, backslash or control character.
fn plain(s: &str) -> bool {
    !s.bytes()
        .any(|b| b == b'"' || b == b'\\' || b == b'\'' || b < 0x20 || b == 0x7f)
}

/// A string as the TOML writer writes it.
fn toml_string(s: &str) -> String {
    if plain(s) {
        format!("\"{s}\"")
    } else {
        toml::Value::String(s.to_string()).to_string()
    }
}

/// Writes the session's text, byte for byte `toml::to_string_pretty` of `to_file`, to
/// `out` with no copy of its bulky lists: the rest of the file is made as text with one
/// entry in each list's place (`PLACE`), and each list is written there entry by entry
/// from the session itself. A save of 100,000 episodes of IF in the eight-and-four room so
/// holds the session and the rest's text (under 1 MB), not the file's parts, `toml`'s
/// buffer and the text, each some 77 MiB.
pub fn write_session(out: &mut dyn std::io::Write, session: &Session) -> std::io::Result<()> {
    use crate::agent::BulkList;
    let mut f = session.to_file_without_bulk();
    let mut lists = Vec::new();
    let mut place = |list: BulkList, entries: &mut Vec<String>| {
        if session.bulk_len(list) > 0 {
            *entries = vec![PLACE.to_string()];
            lists.push(list);
        }
    };
    place(BulkList::QTable, &mut f.q.table);
    place(BulkList::PhiQTable, &mut f.phi_q.table);
    if let Some(e) = f.episodes.as_mut() {
        place(BulkList::EpisodeLines, &mut e.lines);
    }
    for (k, r) in f.replays.iter_mut().enumerate() {
        place(BulkList::ReplaySteps(k), &mut r.steps);
    }
    if let Some(r) = f.replay_so_far.as_mut() {
        place(BulkList::ReplaySoFarSteps, &mut r.steps);
    }
    let rest = text_of(&buffer_of(&f));
    drop(f);
    let marker = format!("[{}]\n", toml_string(PLACE));
    let places = rest
        .split_inclusive('\n')
        .filter(|l| l.ends_with(&marker))
        .count();
    if places != lists.len() {
        // a string of the session reads as a place: the text is made whole, from the parts
        return out.write_all(pretty_text(session).as_bytes());
    }
    let mut lists = lists.into_iter();
    for line in rest.split_inclusive('\n') {
        let list = line
            .strip_suffix(&marker)
            .and_then(|key| Some((key, lists.next()?)));
        match list {
            Some((key, list)) => write_list(out, key, session, list)?,
            None => out.write_all(line.as_bytes())?,
        }
    }
    Ok(())
}

/// The whole text through the file's parts and `toml`'s buffer.
fn pretty_text(session: &Session) -> String {
    text_of(&buffer_of(&session.to_file()))
}

/// A bulky list after its key (`key`, `table = `), as the TOML writer writes an array of
/// strings: on its line when it has one entry, else one entry to a line.
fn write_list(
    out: &mut dyn std::io::Write,
    key: &str,
    session: &Session,
    list: crate::agent::BulkList,
) -> std::io::Result<()> {
    let one = session.bulk_len(list) == 1;
    write!(out, "{key}[")?;
    session.bulk_lines(list, &mut |entry| {
        let sep = if one { "" } else { "\n    " };
        let comma = if one { "" } else { "," };
        if plain(entry) {
            write!(out, "{sep}\"{entry}\"{comma}")
        } else {
            write!(out, "{sep}{}{comma}", toml_string(entry))
        }
    })?;
    out.write_all(if one { b"]\n" } else { b"\n]\n" })
}

/// Writes the session to `path` atomically (temp file, fsync, rename): an interrupted save
/// leaves the previous file as it was.
pub fn save(path: &Path, session: &Session) -> Result<(), FileError> {
    save_within(path, session, MAX_SAVE_BYTES)
}

/// `save` with the longest text `max` (the tests lower it): the text is written straight
/// into the temporary file, and one longer than `max` is refused before anything is
/// renamed (and no more of it written).
pub fn save_within(path: &Path, session: &Session, max: u64) -> Result<(), FileError> {
    if let Some(why) = session.unsavable() {
        return Err(FileError::Io(std::io::Error::other(why)));
    }
    make_folder(path)?;
    crate::files::write_atomic_with(path, |out| {
        let mut within = Within {
            out,
            written: 0,
            max,
        };
        write_session(&mut within, session)?;
        match within.written {
            n if n > max => Err(over(n, max)),
            _ => Ok(()),
        }
    })
}

/// A writer that passes on the first `max` bytes and counts them all.
struct Within<'a> {
    out: &'a mut dyn std::io::Write,
    written: u64,
    max: u64,
}

impl std::io::Write for Within<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.written += buf.len() as u64;
        if self.written <= self.max {
            self.out.write_all(buf)?;
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

/// Why a text of `n` bytes is not written.
fn over(n: u64, max: u64) -> std::io::Error {
    std::io::Error::other(format!(
        "the session's text is {n} bytes, over the {max} a load reads: nothing was written"
    ))
}

/// Creates the folder of `path` (`saves/`) if need be.
fn make_folder(path: &Path) -> Result<(), FileError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    Ok(())
}

/// Writes a session file's text as `save` does, creating its folder (`saves/`) if need be;
/// a text longer than a load reads is refused and nothing is written.
pub fn write(path: &Path, text: &str) -> Result<(), FileError> {
    write_within(path, text, MAX_SAVE_BYTES)
}

/// `write` with the longest text `max` (the tests lower it).
pub fn write_within(path: &Path, text: &str, max: u64) -> Result<(), FileError> {
    if text.len() as u64 > max {
        return Err(FileError::Io(over(text.len() as u64, max)));
    }
    make_folder(path)?;
    crate::files::write_atomic(path, text.as_bytes())
}

/// The session a file's text describes; `file` names it in errors.
pub fn from_toml(text: &str, file: &str) -> Result<Session, SaveError> {
    // the bulky lists are read in place, the rest by the TOML reader (`bulk`)
    session_of(text, file, bulk::split(text))
}

/// The session of a file's text, its bulky lists read as `split` took them out.
fn session_of<'a>(text: &'a str, file: &str, split: bulk::Split<'a>) -> Result<Session, SaveError> {
    // what the file holds is echoed escaped (an ESC in a save cannot clear the terminal)
    // and cut (a value of 100,000 characters is shown by its first 120 and its length)
    let fail = |line: Option<usize>, message: String| SaveError {
        file: file.to_string(),
        line,
        message: crate::escape::shorten(&crate::escape::escape_controls(&message)),
    };
    let f: SessionFile = toml::from_str(&split.rest).map_err(|e| {
        let line =
            (e.span()).map(|s| split.file_line(split.rest[..s.start].matches('\n').count() + 1));
        fail(line, e.message().trim().to_string())
    })?;
    let bulk::Split { rest, bulk, .. } = split;
    drop(rest);
    let layout = Layout::from_toml(&f.layout, &format!("{file}: layout"))
        .map_err(|e| fail(line_of(text, "layout"), format!("layout: {e}")))?;
    Session::from_parts(&f, &bulk, layout).map_err(|e| fail(line_of(text, &e.key), e.to_string()))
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
    use proptest::prelude::*;

    /// What the TOML reader alone makes of a text: the session's text, or the refusal,
    /// as `from_toml` gave them before it read the bulky lists in place.
    fn through_toml(text: &str) -> Result<String, SaveError> {
        session_of(text, "s.toml", bulk::Split::whole(text)).map(|s| to_toml(&s))
    }

    /// A save with every bulky list: a Q-table, a history, replays and one in progress.
    fn a_save() -> &'static str {
        static TEXT: std::sync::OnceLock<String> = std::sync::OnceLock::new();
        TEXT.get_or_init(|| {
            let mut config =
                SessionConfig::new(Layout::classic(), AgentKind::If, StartMode::Random, 5);
            config.teacher = crate::instruct::TeacherKind::Noisy(0.3);
            let mut s = crate::experiment::run(config, 14, &mut |_, _| {}).unwrap();
            for _ in 0..3 {
                s.step();
            }
            to_toml(&s)
        })
    }

    #[test]
    fn a_save_reads_in_place_as_the_toml_reader_reads_it() {
        let text = a_save();
        for list in [
            "[q]\nepsilon",
            "[episodes]",
            "[[replays]]",
            "[replay_so_far]",
        ] {
            assert!(text.contains(list), "{list}");
        }
        let s = from_toml(text, "s.toml").unwrap();
        assert_eq!(to_toml(&s), text);
        assert_eq!(through_toml(text).unwrap(), text);
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]
        /// A save edited anywhere (a character taken out, put in or changed) reads in place
        /// as the TOML reader reads it: the same session, or the same refusal at the same line.
        #[test]
        fn an_edited_save_reads_in_place_as_the_toml_reader_reads_it(
            edits in proptest::collection::vec((0.0..1.0f64, 0..3u8, proptest::sample::select(
                vec!['"', '\\', '[', ']', ',', '#', '\n', '\'', ' ', '=', '1', 'x', '\t', '{'])), 1..4)
        ) {
            let mut text = a_save().to_string();
            for (at, kind, c) in edits {
                let mut i = (at * text.len() as f64) as usize;
                while !text.is_char_boundary(i) {
                    i -= 1;
                }
                match kind {
                    0 if i < text.len() => {
                        text.remove(i);
                    }
                    1 => text.insert(i, c),
                    _ if i < text.len() => {
                        text.remove(i);
                        text.insert(i, c);
                    }
                    _ => {}
                }
            }
            let here = from_toml(&text, "s.toml").map(|s| to_toml(&s));
            prop_assert_eq!(here, through_toml(&text));
        }
    }

    #[test]
    fn the_text_streamed_and_in_one_pass_is_the_tomls_pretty_text() {
        let dir = std::env::temp_dir().join(format!("sorter-streamed-{}", std::process::id()));
        for (agent, episodes, steps) in [
            (AgentKind::If, 40, 0),
            (AgentKind::Q, 30, 5),
            (AgentKind::Phi, 12, 2),
            // no history, one replay of one step, one entry in each Q-table
            (AgentKind::Q, 0, 1),
            (AgentKind::If, 1, 0),
        ] {
            let mut config = SessionConfig::new(Layout::classic(), agent, StartMode::Random, 3);
            config.teacher = crate::instruct::TeacherKind::Noisy(0.3);
            let mut s = crate::experiment::run(config, episodes, &mut |_, _| {}).unwrap();
            for _ in 0..steps {
                s.step();
            }
            let file = s.to_file();
            let old = toml::to_string_pretty(&file).unwrap();
            assert_eq!(pretty(&file), old, "{agent}");
            // streamed from the session, with no parts: the same bytes
            assert_eq!(to_toml(&s), old, "{agent} {episodes} {steps}");
            let path = dir.join("s.toml");
            save(&path, &s).unwrap();
            assert_eq!(std::fs::read_to_string(&path).unwrap(), old);
            // one byte short of the limit: refused, and the file left as it was
            let e = save_within(&path, &s, old.len() as u64 - 1).unwrap_err();
            assert_eq!(
                e.to_string(),
                format!(
                    "the session's text is {} bytes, over the {} a load reads: nothing was written",
                    old.len(),
                    old.len() - 1
                )
            );
            assert_eq!(std::fs::read_to_string(&path).unwrap(), old);
            assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

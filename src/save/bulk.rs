//! The bulky lists of a session file read straight from its text. A save of 100,000
//! episodes of IF in the eight-and-four room holds a Q-table of a million lines and a
//! history of 100,000; read by the TOML reader, each would be a value of its tree and
//! then a string of its own, ten times the text at the reader's peak (802 MiB of live
//! allocations for a text of 77 MiB). Here each such list, written one entry to a
//! line as the writer writes it, is taken out of the text handed to the TOML reader
//! (`table = [` ... `]` becomes `table = []`) and read in place, line by line
//! ([`Lines::Text`]). A list in any other shape is left to the TOML reader, which reads
//! it as before: what the session gets is the same either way, since an entry is taken
//! out only if it is a string with no escape, which TOML reads as the text between its
//! quotes.

use crate::agent::{Bulk, Lines};

/// A session file's text with its bulky lists taken out for the TOML reader, the lists,
/// and where they were, so that a line the reader names can be named in the file.
pub(super) struct Split<'a> {
    /// The text the TOML reader reads: the file's, without the entries of `bulk`.
    pub rest: String,
    pub bulk: Bulk<'a>,
    /// For each list taken out: the line of `rest` where it was (1-based) and the lines of
    /// the file taken out there.
    cuts: Vec<(usize, usize)>,
}

impl Split<'_> {
    /// The text with nothing taken out: all of it for the TOML reader.
    #[cfg(test)]
    pub fn whole(text: &str) -> Split<'_> {
        Split {
            rest: text.to_string(),
            bulk: Bulk::default(),
            cuts: Vec::new(),
        }
    }

    /// The line of the file that line `line` of `rest` stands on.
    pub fn file_line(&self, line: usize) -> usize {
        line + (self.cuts.iter())
            .take_while(|c| c.0 < line)
            .map(|c| c.1)
            .sum::<usize>()
    }
}

/// The table the lines stand in, among those whose lists are read here.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Section {
    Q,
    PhiQ,
    Episodes,
    /// `replays[k]`.
    Replay(usize),
    ReplaySoFar,
    Other,
}

impl Section {
    /// The table a header line (trimmed) opens, `replays` the `[[replays]]` before it.
    fn of(header: &str, replays: &mut usize) -> Section {
        match header {
            "[q]" => Section::Q,
            "[phi_q]" => Section::PhiQ,
            "[episodes]" => Section::Episodes,
            "[[replays]]" => {
                *replays += 1;
                Section::Replay(*replays - 1)
            }
            "[replay_so_far]" => Section::ReplaySoFar,
            _ => Section::Other,
        }
    }

    /// The line that opens this table's bulky list.
    fn opening(self) -> Option<&'static str> {
        match self {
            Section::Q | Section::PhiQ => Some("table = ["),
            Section::Episodes => Some("lines = ["),
            Section::Replay(_) | Section::ReplaySoFar => Some("steps = ["),
            Section::Other => None,
        }
    }

    /// Where in `bulk` this table's list goes.
    fn put<'a>(self, bulk: &mut Bulk<'a>, lines: Lines<'a>) {
        let lines = Some(lines);
        match self {
            Section::Q => bulk.q_table = lines,
            Section::PhiQ => bulk.phi_q_table = lines,
            Section::Episodes => bulk.episode_lines = lines,
            Section::Replay(k) => {
                if bulk.replay_steps.len() <= k {
                    bulk.replay_steps.resize(k + 1, None);
                }
                bulk.replay_steps[k] = lines;
            }
            Section::ReplaySoFar => bulk.replay_so_far_steps = lines,
            Section::Other => {}
        }
    }
}

/// The text split: each bulky list written one simple string to a line is taken out.
pub(super) fn split(text: &str) -> Split<'_> {
    let mut lexer = Lexer::default();
    let mut section = Section::Other;
    let mut bulk = Bulk::default();
    // byte ranges taken out: from after a list's `[` to its `]`
    let mut taken: Vec<(usize, usize)> = Vec::new();
    let mut cuts = Vec::new();
    let (mut at, mut line, mut removed, mut replays) = (0, 0, 0, 0);
    while at < text.len() {
        let end = text[at..].find('\n').map_or(text.len(), |n| at + n + 1);
        let here = &text[at..end];
        line += 1;
        let top = lexer.string.is_none() && lexer.depth == 0;
        let t = here.trim();
        if top && t.starts_with('[') {
            // a header stands alone on its line (a comment may follow)
            section = Section::of(t, &mut replays);
            at = end;
            continue;
        }
        if top
            && section.opening() == Some(t)
            && let Some(list) = entries(text, end)
        {
            let open = at + here.trim_end().len();
            taken.push((open, list.close));
            cuts.push((line - removed, list.len + 1));
            let lines = Lines::Text {
                body: &text[end..list.body_end],
                len: list.len,
            };
            section.put(&mut bulk, lines);
            line += list.len + 1;
            removed += list.len + 1;
            at = list.after;
            continue;
        }
        lexer.line(here);
        at = end;
    }
    let kept = text.len() - taken.iter().map(|(a, b)| b - a).sum::<usize>();
    let mut rest = String::with_capacity(kept);
    let mut from = 0;
    for (a, b) in taken {
        rest.push_str(&text[from..a]);
        from = b;
    }
    rest.push_str(&text[from..]);
    Split { rest, bulk, cuts }
}

/// A list's entries, read from the line after its opening line.
struct List {
    len: usize,
    /// Where its entries' lines end: the start of its closing line.
    body_end: usize,
    /// Where its `]` is.
    close: usize,
    /// Where the line after its closing line starts.
    after: usize,
}

/// The list whose entries start at `from`, if each is a line `"ENTRY",` (the last one's
/// comma may be left out) whose entry has no quote, backslash or control character, and a
/// line `]` closes it.
fn entries(text: &str, from: usize) -> Option<List> {
    let (mut at, mut len, mut open) = (from, 0, true);
    while at < text.len() {
        let end = text[at..].find('\n').map_or(text.len(), |n| at + n + 1);
        let here = &text[at..end];
        let t = here.trim();
        if t == "]" {
            return Some(List {
                len,
                body_end: at,
                close: at + here.find(']')?,
                after: end,
            });
        }
        // an entry after one with no comma is not TOML: the reader says so
        if !open {
            return None;
        }
        let (entry, comma) = match t.strip_suffix(',') {
            Some(e) => (e, true),
            None => (t, false),
        };
        let inner = entry.strip_prefix('"')?.strip_suffix('"')?;
        if inner
            .bytes()
            .any(|b| b == b'"' || b == b'\\' || b < 0x20 || b == 0x7f)
        {
            return None;
        }
        open = comma;
        len += 1;
        at = end;
    }
    None
}

/// Where TOML's reading stands at the end of a line: inside a multi-line string (its
/// closing delimiter's quote) or not, and how deep inside arrays and inline tables, which
/// may span lines. A header is a line that starts with `[` outside both.
#[derive(Default)]
struct Lexer {
    string: Option<u8>,
    depth: usize,
}

impl Lexer {
    fn line(&mut self, line: &str) {
        let b = line.as_bytes();
        let mut i = 0;
        while i < b.len() {
            if let Some(q) = self.string {
                match multi_line_end(b, i, q) {
                    Some(end) => {
                        self.string = None;
                        i = end;
                    }
                    None => return,
                }
                continue;
            }
            match b[i] {
                b'#' => return,
                q @ (b'"' | b'\'') if b[i..].starts_with(&[q, q, q]) => {
                    self.string = Some(q);
                    i += 3;
                }
                q @ (b'"' | b'\'') => i = one_line_end(b, i + 1, q),
                b'[' | b'{' => {
                    self.depth += 1;
                    i += 1;
                }
                b']' | b'}' => {
                    self.depth = self.depth.saturating_sub(1);
                    i += 1;
                }
                _ => i += 1,
            }
        }
    }
}

/// Where a multi-line string closed by three `q` ends, from `i` on in this line, if it
/// ends there: up to two more quotes before the delimiter belong to the string, and in a
/// basic one (`"""`) a backslash escapes the character after it.
fn multi_line_end(b: &[u8], mut i: usize, q: u8) -> Option<usize> {
    while i < b.len() {
        if q == b'"' && b[i] == b'\\' {
            i += 2;
            continue;
        }
        if b[i..].starts_with(&[q, q, q]) {
            let mut end = i + 3;
            while end < b.len() && end < i + 5 && b[end] == q {
                end += 1;
            }
            return Some(end);
        }
        i += 1;
    }
    None
}

/// Where a one-line string quoted by `q` ends, from `i` on (the line's end if it does not).
fn one_line_end(b: &[u8], mut i: usize, q: u8) -> usize {
    while i < b.len() {
        if q == b'"' && b[i] == b'\\' {
            i += 2;
            continue;
        }
        if b[i] == q {
            return i + 1;
        }
        i += 1;
    }
    b.len()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines(l: Option<Lines<'_>>) -> Vec<&str> {
        l.map_or(Vec::new(), |l| l.iter().collect())
    }

    #[test]
    fn the_lists_written_one_string_to_a_line_are_taken_out_and_the_lines_placed() {
        let text = "layout = \"\"\"\n[q]\ntable = [\n\"\"\"\n\n[q]\nepsilon = 0.1\ntable = [\n    \"1 0:2:3\",\n    \"5 1:1:1\",\n]\n\n[phi_q]\ntable = [\n    \"2 0:1:1\"\n]\n[episodes]\nlines = [\n  \"a\", \"b\",\n]\nx = 1\n";
        let s = split(text);
        assert_eq!(lines(s.bulk.q_table), ["1 0:2:3", "5 1:1:1"]);
        assert_eq!(lines(s.bulk.phi_q_table), ["2 0:1:1"]);
        // two entries on a line: left to the TOML reader
        assert!(s.bulk.episode_lines.is_none());
        assert!(
            s.rest
                .contains("[q]\nepsilon = 0.1\ntable = []\n\n[phi_q]\ntable = []\n")
        );
        // the layout's text is a string: its `[q]` and `table = [` are not the table's
        assert!(
            s.rest
                .starts_with("layout = \"\"\"\n[q]\ntable = [\n\"\"\"")
        );
        let at = |needle: &str| s.rest[..s.rest.find(needle).unwrap()].matches('\n').count() + 1;
        let file = |needle: &str| text[..text.find(needle).unwrap()].matches('\n').count() + 1;
        for needle in ["[phi_q]", "[episodes]", "x = 1"] {
            assert_eq!(s.file_line(at(needle)), file(needle), "{needle}");
        }
        let v: toml::Table = toml::from_str(&s.rest).unwrap();
        assert_eq!(v["episodes"]["lines"].as_array().unwrap().len(), 2);
    }

    #[test]
    fn a_list_that_is_not_plain_strings_one_to_a_line_is_left_to_the_reader() {
        for body in [
            "    \"a\\\"b\",\n",
            "    \"a\"\n    \"b\",\n",
            "    'a',\n",
            "    \"a\", # note\n",
            "\n    \"a\",\n",
            "    \"a\tb\",\n",
        ] {
            let text = format!("[q]\ntable = [\n{body}]\n");
            let s = split(&text);
            assert!(s.bulk.q_table.is_none(), "{body:?}");
            assert_eq!(s.rest, text);
        }
        // a list inside another, or in a table of another name, is not a bulky list
        for text in [
            "x = [\n[q]\ntable = [\n    \"a\",\n]\n]\n",
            "[qq]\ntable = [\n    \"a\",\n]\n",
            "[q]\ny = '''\n'''\nz = \"\"\"\\\"\"\"\"\n[r]\ntable = [\n    \"a\",\n]\n",
        ] {
            assert!(split(text).bulk.q_table.is_none(), "{text}");
        }
        let text = "[q]\ny = \"\"\"a\"\"\"\"\"\ntable = [\n    \"a\",\n]\n";
        assert_eq!(lines(split(text).bulk.q_table), ["a"]);
    }
}

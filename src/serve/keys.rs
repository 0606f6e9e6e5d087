//! Keys from the raw bytes an SSH client sends: printable characters (UTF-8), Enter,
//! Backspace, Tab, Ctrl-letters (Ctrl-C among them), Esc, and the escape sequences of the
//! arrows, Home/End, Page Up/Down, Delete, Insert and F1-F12 in both their CSI (`ESC [`)
//! and SS3 (`ESC O`) forms, as crossterm's [`KeyEvent`]s, so that a visitor's keys go to the
//! same `update` as the local app's. A sequence may arrive split across packets: the
//! unfinished part waits for the next packet, and a lone ESC that nothing follows within a
//! moment ([`KeyParser::flush`]) is the Esc key.

use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};

/// The longest sequence waited for; anything longer is dropped as noise.
const MAX_PENDING: usize = 32;
const ESC: u8 = 0x1b;

/// The parser's state: the bytes of an unfinished key.
#[derive(Debug, Default)]
pub struct KeyParser {
    pending: Vec<u8>,
    /// The last byte was CR, so that a CR LF pair is one Enter.
    after_cr: bool,
}

/// What the front of the pending bytes is.
enum Parse {
    /// A key (or nothing, for a sequence that means no key here) taking this many bytes.
    Done(Option<KeyEvent>, usize),
    /// The start of a key whose rest has not arrived.
    Unfinished,
}

impl KeyParser {
    pub fn new() -> KeyParser {
        KeyParser::default()
    }

    /// The keys these bytes finish; an unfinished key waits for more.
    pub fn feed(&mut self, bytes: &[u8]) -> Vec<KeyEvent> {
        self.pending.extend_from_slice(bytes);
        let mut keys = Vec::new();
        let mut at = 0;
        while at < self.pending.len() {
            match parse(&self.pending[at..]) {
                Parse::Done(key, used) => {
                    let lf_after_cr = self.after_cr && self.pending[at] == b'\n';
                    self.after_cr = self.pending[at] == b'\r';
                    if !lf_after_cr {
                        keys.extend(key);
                    }
                    at += used;
                }
                Parse::Unfinished => break,
            }
        }
        self.pending.drain(..at);
        if self.pending.len() > MAX_PENDING {
            self.pending.clear();
        }
        keys
    }

    /// Whether an unfinished key waits (a lone ESC, half a sequence or half a character).
    pub fn waiting(&self) -> bool {
        !self.pending.is_empty()
    }

    /// After a pause with nothing more: a waiting ESC is the Esc key (and what followed it
    /// is read again on its own); half a character is dropped.
    pub fn flush(&mut self) -> Vec<KeyEvent> {
        let pending = std::mem::take(&mut self.pending);
        match pending.split_first() {
            Some((&ESC, rest)) => {
                let mut keys = vec![key(KeyCode::Esc)];
                keys.extend(self.feed(rest));
                // what is still unfinished after the ESC is dropped too
                self.pending.clear();
                keys
            }
            _ => Vec::new(),
        }
    }
}

fn key(code: KeyCode) -> KeyEvent {
    KeyEvent::new(code, KeyModifiers::NONE)
}

fn with(code: KeyCode, modifiers: KeyModifiers) -> KeyEvent {
    KeyEvent::new(code, modifiers)
}

/// The key at the front of `b` (not empty).
fn parse(b: &[u8]) -> Parse {
    match b[0] {
        ESC => escape(b),
        b'\r' | b'\n' => Parse::Done(Some(key(KeyCode::Enter)), 1),
        b'\t' => Parse::Done(Some(key(KeyCode::Tab)), 1),
        0x7f | 0x08 => Parse::Done(Some(key(KeyCode::Backspace)), 1),
        0 => Parse::Done(Some(with(KeyCode::Char(' '), KeyModifiers::CONTROL)), 1),
        c @ 1..=26 => Parse::Done(
            Some(with(
                KeyCode::Char((b'a' + c - 1) as char),
                KeyModifiers::CONTROL,
            )),
            1,
        ),
        0x1c..=0x1f => Parse::Done(None, 1),
        _ => character(b),
    }
}

/// A printable character, ASCII or UTF-8.
fn character(b: &[u8]) -> Parse {
    let len = match b[0] {
        0x00..=0x7f => 1,
        0xc0..=0xdf => 2,
        0xe0..=0xef => 3,
        0xf0..=0xf7 => 4,
        _ => return Parse::Done(None, 1),
    };
    if b.len() < len {
        return Parse::Unfinished;
    }
    match std::str::from_utf8(&b[..len])
        .ok()
        .and_then(|s| s.chars().next())
    {
        Some(c) if c.is_ascii_uppercase() => {
            Parse::Done(Some(with(KeyCode::Char(c), KeyModifiers::SHIFT)), len)
        }
        Some(c) if !c.is_control() => Parse::Done(Some(key(KeyCode::Char(c))), len),
        _ => Parse::Done(None, len),
    }
}

/// A sequence starting with ESC: CSI, SS3, Alt with a character, or ESC twice.
fn escape(b: &[u8]) -> Parse {
    let Some(&second) = b.get(1) else {
        return Parse::Unfinished;
    };
    match second {
        b'[' => csi(b),
        b'O' => match b.get(2) {
            None => Parse::Unfinished,
            Some(&c) => Parse::Done(ss3(c), 3),
        },
        // ESC ESC: the first is the Esc key
        ESC => Parse::Done(Some(key(KeyCode::Esc)), 1),
        _ => match character(&b[1..]) {
            Parse::Unfinished => Parse::Unfinished,
            Parse::Done(Some(k), used) => Parse::Done(
                Some(with(k.code, k.modifiers | KeyModifiers::ALT)),
                used + 1,
            ),
            Parse::Done(None, used) => Parse::Done(None, used + 1),
        },
    }
}

/// `ESC O x`: the arrows and Home/End in the application mode, F1-F4.
fn ss3(c: u8) -> Option<KeyEvent> {
    let code = match c {
        b'A' => KeyCode::Up,
        b'B' => KeyCode::Down,
        b'C' => KeyCode::Right,
        b'D' => KeyCode::Left,
        b'H' => KeyCode::Home,
        b'F' => KeyCode::End,
        b'M' => KeyCode::Enter,
        b'P'..=b'S' => KeyCode::F(c - b'P' + 1),
        _ => return None,
    };
    Some(key(code))
}

/// `ESC [ params final`: parameters are digits and `;`, the final byte 0x40-0x7e.
fn csi(b: &[u8]) -> Parse {
    let Some(end) = b[2..].iter().position(|c| (0x40..=0x7e).contains(c)) else {
        // still the parameters: wait for the final byte
        return if b[2..].iter().all(|c| (0x20..=0x3f).contains(c)) {
            Parse::Unfinished
        } else {
            Parse::Done(None, b.len())
        };
    };
    let end = end + 2;
    let params = std::str::from_utf8(&b[2..end]).unwrap_or("");
    let mut numbers = params.split(';').map(|p| p.parse::<u16>().ok());
    let first = numbers.next().flatten();
    let modifiers = numbers
        .next()
        .flatten()
        .map(modifiers_of)
        .unwrap_or(KeyModifiers::NONE);
    let code = match b[end] {
        b'A' => Some(KeyCode::Up),
        b'B' => Some(KeyCode::Down),
        b'C' => Some(KeyCode::Right),
        b'D' => Some(KeyCode::Left),
        b'H' => Some(KeyCode::Home),
        b'F' => Some(KeyCode::End),
        b'Z' => {
            return Parse::Done(Some(with(KeyCode::BackTab, KeyModifiers::SHIFT)), end + 1);
        }
        b'~' => match first {
            Some(1 | 7) => Some(KeyCode::Home),
            Some(2) => Some(KeyCode::Insert),
            Some(3) => Some(KeyCode::Delete),
            Some(4 | 8) => Some(KeyCode::End),
            Some(5) => Some(KeyCode::PageUp),
            Some(6) => Some(KeyCode::PageDown),
            Some(n @ 11..=15) => Some(KeyCode::F((n - 10) as u8)),
            Some(n @ 17..=21) => Some(KeyCode::F((n - 11) as u8)),
            Some(n @ 23..=24) => Some(KeyCode::F((n - 12) as u8)),
            _ => None,
        },
        _ => None,
    };
    Parse::Done(code.map(|c| with(c, modifiers)), end + 1)
}

/// xterm's modifier parameter: 1 + Shift(1) + Alt(2) + Ctrl(4).
fn modifiers_of(n: u16) -> KeyModifiers {
    let bits = n.saturating_sub(1);
    let mut m = KeyModifiers::NONE;
    if bits & 1 != 0 {
        m |= KeyModifiers::SHIFT;
    }
    if bits & 2 != 0 {
        m |= KeyModifiers::ALT;
    }
    if bits & 4 != 0 {
        m |= KeyModifiers::CONTROL;
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn codes(keys: &[KeyEvent]) -> Vec<KeyCode> {
        keys.iter().map(|k| k.code).collect()
    }

    #[test]
    fn serve_keys_plain_bytes() {
        let mut p = KeyParser::new();
        let keys = p.feed(b"q?a\r\x7f\t");
        assert_eq!(
            codes(&keys),
            [
                KeyCode::Char('q'),
                KeyCode::Char('?'),
                KeyCode::Char('a'),
                KeyCode::Enter,
                KeyCode::Backspace,
                KeyCode::Tab
            ]
        );
        let ctrl_c = p.feed(b"\x03");
        assert_eq!(
            ctrl_c,
            [KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL)]
        );
        // CR LF is one Enter, LF alone is one too
        assert_eq!(codes(&p.feed(b"\r\n\n")), [KeyCode::Enter, KeyCode::Enter]);
        let upper = p.feed(b"Q");
        assert_eq!(upper[0].code, KeyCode::Char('Q'));
        assert_eq!(codes(&p.feed("é".as_bytes())), [KeyCode::Char('é')]);
        assert!(!p.waiting());
    }

    #[test]
    fn serve_keys_escape_sequences() {
        let mut p = KeyParser::new();
        assert_eq!(
            codes(&p.feed(b"\x1b[A\x1b[B\x1b[C\x1b[D\x1bOA\x1b[5~\x1b[6~\x1b[3~\x1b[H\x1b[15~")),
            [
                KeyCode::Up,
                KeyCode::Down,
                KeyCode::Right,
                KeyCode::Left,
                KeyCode::Up,
                KeyCode::PageUp,
                KeyCode::PageDown,
                KeyCode::Delete,
                KeyCode::Home,
                KeyCode::F(5)
            ]
        );
        let ctrl_right = p.feed(b"\x1b[1;5C");
        assert_eq!(
            ctrl_right,
            [KeyEvent::new(KeyCode::Right, KeyModifiers::CONTROL)]
        );
        // an unknown sequence is no key, and what follows is read
        assert_eq!(codes(&p.feed(b"\x1b[200~x")), [KeyCode::Char('x')]);
        let alt = p.feed(b"\x1bq");
        assert_eq!(alt, [KeyEvent::new(KeyCode::Char('q'), KeyModifiers::ALT)]);
    }

    #[test]
    fn serve_keys_split_across_packets() {
        // every split of a stream of keys gives the same keys
        let stream: &[u8] = b"\x1b[Ax\x1bOB\x1b[1;5D\xc3\xa9\x1b[6~\r";
        let mut whole = KeyParser::new();
        let expected = whole.feed(stream);
        assert_eq!(expected.len(), 7);
        for cut in 0..=stream.len() {
            let mut p = KeyParser::new();
            let mut keys = p.feed(&stream[..cut]);
            keys.extend(p.feed(&stream[cut..]));
            assert_eq!(keys, expected, "split at {cut}");
        }
        // one byte at a time
        let mut p = KeyParser::new();
        let keys: Vec<KeyEvent> = stream.iter().flat_map(|b| p.feed(&[*b])).collect();
        assert_eq!(keys, expected);
    }

    #[test]
    fn serve_keys_lone_escape_is_esc_after_a_pause() {
        let mut p = KeyParser::new();
        assert!(p.feed(b"\x1b").is_empty());
        assert!(p.waiting());
        assert_eq!(codes(&p.flush()), [KeyCode::Esc]);
        assert!(!p.waiting());
        // ESC ESC: the first is Esc at once, the second waits
        assert_eq!(codes(&p.feed(b"\x1b\x1b")), [KeyCode::Esc]);
        assert_eq!(codes(&p.flush()), [KeyCode::Esc]);
        // half a sequence left by a pause: Esc, and the rest is read as it is
        assert!(p.feed(b"\x1b[").is_empty());
        assert_eq!(codes(&p.flush()), [KeyCode::Esc, KeyCode::Char('[')]);
        // noise never grows the buffer without bound
        let mut p = KeyParser::new();
        let mut noise = b"\x1b[".to_vec();
        noise.extend(std::iter::repeat_n(b'1', 100));
        p.feed(&noise);
        assert!(!p.waiting());
    }
}

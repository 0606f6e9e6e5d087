//! Keys and mouse reports from the raw bytes an SSH client sends: printable characters
//! (UTF-8), Enter, Backspace, Tab, Ctrl-letters (Ctrl-C among them), Esc, the escape
//! sequences of the arrows, Home/End, Page Up/Down, Delete, Insert and F1-F12 in both their
//! CSI (`ESC [`) and SS3 (`ESC O`) forms, and the mouse in xterm's SGR encoding (`ESC [ <
//! b ; x ; y M`), urxvt's (`ESC [ b ; x ; y M`) and the legacy X10 one (`ESC [ M` and
//! three bytes), as crossterm's [`Event`]s, so that a visitor's input goes to the same
//! `update` as the local app's. A sequence may arrive split across packets: the unfinished
//! part waits for the next packet, and a lone ESC that nothing follows within a moment
//! ([`InputParser::flush`]) is the Esc key.

use ratatui::crossterm::event::{
    Event, KeyCode, KeyEvent, KeyModifiers, MouseButton, MouseEvent, MouseEventKind,
};

/// The longest sequence waited for; anything longer is dropped as noise.
const MAX_PENDING: usize = 32;
const ESC: u8 = 0x1b;

/// The parser's state: the bytes of an unfinished key or mouse report.
#[derive(Debug, Default)]
pub struct InputParser {
    pending: Vec<u8>,
    /// The last byte was CR, so that a CR LF pair is one Enter.
    after_cr: bool,
}

/// What the front of the pending bytes is.
enum Parse {
    /// A key or a mouse report (or nothing, for a sequence that means nothing here) taking
    /// this many bytes.
    Done(Option<Event>, usize),
    /// The start of a key whose rest has not arrived.
    Unfinished,
}

impl InputParser {
    pub fn new() -> InputParser {
        InputParser::default()
    }

    /// The keys and mouse reports these bytes finish; an unfinished one waits for more.
    pub fn feed(&mut self, bytes: &[u8]) -> Vec<Event> {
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
    pub fn flush(&mut self) -> Vec<Event> {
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

fn key(code: KeyCode) -> Event {
    Event::Key(KeyEvent::new(code, KeyModifiers::NONE))
}

fn with(code: KeyCode, modifiers: KeyModifiers) -> Event {
    Event::Key(KeyEvent::new(code, modifiers))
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
            Parse::Done(Some(Event::Key(k)), used) => Parse::Done(
                Some(with(k.code, k.modifiers | KeyModifiers::ALT)),
                used + 1,
            ),
            Parse::Done(_, used) => Parse::Done(None, used + 1),
        },
    }
}

/// `ESC O x`: the arrows and Home/End in the application mode, F1-F4.
fn ss3(c: u8) -> Option<Event> {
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
    if b.get(2) == Some(&b'M') {
        return legacy_mouse(b);
    }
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
    if matches!(b[end], b'M' | b'm') {
        return Parse::Done(sgr_mouse(params, b[end] == b'm'), end + 1);
    }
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

/// `ESC [ M b x y`: the X10 encoding, each of the three bytes 32 more than its value, the
/// coordinates from 1 (so only up to column and row 223).
fn legacy_mouse(b: &[u8]) -> Parse {
    let [_, _, _, button, column, row, ..] = *b else {
        return Parse::Unfinished;
    };
    let cell = |v: u8| u16::from(v.saturating_sub(33));
    let event = (button >= 32 && column > 32 && row > 32)
        .then(|| mouse(u16::from(button - 32), false, cell(column), cell(row)))
        .flatten();
    Parse::Done(event, 6)
}

/// The parameters of `ESC [ < b ; x ; y M` (SGR, `m` for a release) or `ESC [ b ; x ; y
/// M` (urxvt, whose `b` is 32 more), the coordinates from 1.
fn sgr_mouse(params: &str, released: bool) -> Option<Event> {
    let (sgr, params) = match params.strip_prefix('<') {
        Some(rest) => (true, rest),
        None => (false, params),
    };
    let mut numbers = params.split(';').map(|p| p.parse::<u16>().ok());
    let (Some(Some(button)), Some(Some(column)), Some(Some(row)), None) = (
        numbers.next(),
        numbers.next(),
        numbers.next(),
        numbers.next(),
    ) else {
        return None;
    };
    let button = if sgr { button } else { button.checked_sub(32)? };
    if column == 0 || row == 0 {
        return None;
    }
    mouse(button, released, column - 1, row - 1)
}

/// xterm's button code: the low two bits the button (3: released, in the legacy forms),
/// 4 Shift, 8 Alt, 16 Ctrl, 32 a motion, 64 the wheel.
fn mouse(code: u16, released: bool, column: u16, row: u16) -> Option<Event> {
    let button = match code & 3 {
        0 => MouseButton::Left,
        1 => MouseButton::Middle,
        _ => MouseButton::Right,
    };
    let kind = match (code & 64 != 0, code & 32 != 0, code & 3) {
        (true, _, 0) => MouseEventKind::ScrollUp,
        (true, _, 1) => MouseEventKind::ScrollDown,
        (true, _, 2) => MouseEventKind::ScrollLeft,
        (true, _, _) => MouseEventKind::ScrollRight,
        (false, true, 3) => MouseEventKind::Moved,
        (false, true, _) => MouseEventKind::Drag(button),
        (false, false, 3) => MouseEventKind::Up(MouseButton::Left),
        (false, false, _) if released => MouseEventKind::Up(button),
        (false, false, _) => MouseEventKind::Down(button),
    };
    let mut modifiers = KeyModifiers::NONE;
    for (bit, m) in [
        (4, KeyModifiers::SHIFT),
        (8, KeyModifiers::ALT),
        (16, KeyModifiers::CONTROL),
    ] {
        if code & bit != 0 {
            modifiers |= m;
        }
    }
    Some(Event::Mouse(MouseEvent {
        kind,
        column,
        row,
        modifiers,
    }))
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

    fn codes(events: &[Event]) -> Vec<KeyCode> {
        events
            .iter()
            .map(|e| match e {
                Event::Key(k) => k.code,
                other => panic!("not a key: {other:?}"),
            })
            .collect()
    }

    fn event(code: KeyCode, modifiers: KeyModifiers) -> Event {
        Event::Key(KeyEvent::new(code, modifiers))
    }

    fn click(kind: MouseEventKind, column: u16, row: u16) -> Event {
        Event::Mouse(MouseEvent {
            kind,
            column,
            row,
            modifiers: KeyModifiers::NONE,
        })
    }

    #[test]
    fn serve_keys_plain_bytes() {
        let mut p = InputParser::new();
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
        assert_eq!(ctrl_c, [event(KeyCode::Char('c'), KeyModifiers::CONTROL)]);
        // CR LF is one Enter, LF alone is one too
        assert_eq!(codes(&p.feed(b"\r\n\n")), [KeyCode::Enter, KeyCode::Enter]);
        assert_eq!(codes(&p.feed(b"Q")), [KeyCode::Char('Q')]);
        assert_eq!(codes(&p.feed("é".as_bytes())), [KeyCode::Char('é')]);
        assert!(!p.waiting());
    }

    #[test]
    fn serve_keys_escape_sequences() {
        let mut p = InputParser::new();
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
        assert_eq!(ctrl_right, [event(KeyCode::Right, KeyModifiers::CONTROL)]);
        // an unknown sequence is no key, and what follows is read
        assert_eq!(codes(&p.feed(b"\x1b[200~x")), [KeyCode::Char('x')]);
        let alt = p.feed(b"\x1bq");
        assert_eq!(alt, [event(KeyCode::Char('q'), KeyModifiers::ALT)]);
    }

    #[test]
    fn serve_keys_split_across_packets() {
        // every split of a stream of keys gives the same keys
        let stream: &[u8] = b"\x1b[Ax\x1bOB\x1b[1;5D\xc3\xa9\x1b[6~\r";
        assert_eq!(same_at_every_split(stream).len(), 7);
    }

    /// The events of `stream` read whole, after checking that every split of it into two
    /// packets, and feeding it one byte at a time, read the same.
    fn same_at_every_split(stream: &[u8]) -> Vec<Event> {
        let expected = InputParser::new().feed(stream);
        for cut in 0..=stream.len() {
            let mut p = InputParser::new();
            let mut events = p.feed(&stream[..cut]);
            events.extend(p.feed(&stream[cut..]));
            assert_eq!(events, expected, "split at {cut}");
        }
        let mut p = InputParser::new();
        let events: Vec<Event> = stream.iter().flat_map(|b| p.feed(&[*b])).collect();
        assert_eq!(events, expected, "one byte at a time");
        expected
    }

    #[test]
    fn serve_keys_lone_escape_is_esc_after_a_pause() {
        let mut p = InputParser::new();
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
        let mut p = InputParser::new();
        let mut noise = b"\x1b[".to_vec();
        noise.extend(std::iter::repeat_n(b'1', 100));
        p.feed(&noise);
        assert!(!p.waiting());
    }

    #[test]
    fn serve_keys_mouse_in_the_sgr_urxvt_and_legacy_encodings() {
        use MouseButton::{Left, Right};
        use MouseEventKind::{Down, ScrollDown, ScrollUp, Up};
        let mut p = InputParser::new();
        // SGR: a left press at column 10, row 5 (from 1) and its release
        assert_eq!(
            p.feed(b"\x1b[<0;10;5M\x1b[<0;10;5m"),
            [click(Down(Left), 9, 4), click(Up(Left), 9, 4)]
        );
        // the wheel, a right press, a Ctrl-click
        assert_eq!(
            p.feed(b"\x1b[<64;1;1M\x1b[<65;300;200M\x1b[<2;3;4M"),
            [
                click(ScrollUp, 0, 0),
                click(ScrollDown, 299, 199),
                click(Down(Right), 2, 3)
            ]
        );
        let ctrl = p.feed(b"\x1b[<16;2;2M");
        assert!(
            matches!(ctrl[..], [Event::Mouse(m)] if m.modifiers == KeyModifiers::CONTROL),
            "{ctrl:?}"
        );
        // urxvt: the button 32 more
        assert_eq!(p.feed(b"\x1b[32;10;5M"), [click(Down(Left), 9, 4)]);
        // legacy X10: ESC [ M and three bytes, each 32 more (coordinates from 1)
        assert_eq!(
            p.feed(&[0x1b, b'[', b'M', 32, 32 + 10, 32 + 5]),
            [click(Down(Left), 9, 4)]
        );
        assert_eq!(
            p.feed(&[0x1b, b'[', b'M', 32 + 3, 32 + 10, 32 + 5]),
            [click(Up(Left), 9, 4)]
        );
        // malformed reports are nothing, and what follows is read
        assert_eq!(codes(&p.feed(b"\x1b[<0;0;5Mx")), [KeyCode::Char('x')]);
        assert_eq!(codes(&p.feed(b"\x1b[<0;5Mx")), [KeyCode::Char('x')]);
        assert_eq!(codes(&p.feed(b"\x1b[<99999;1;1My")), [KeyCode::Char('y')]);
        assert!(!p.waiting());
    }

    #[test]
    fn serve_keys_mouse_reports_split_at_every_byte_parse_the_same() {
        let mut stream: Vec<u8> = b"a\x1b[<0;12;7M\x1b[<0;12;7m\x1b[<65;3;9M".to_vec();
        stream.extend_from_slice(&[0x1b, b'[', b'M', 32, 32 + 40, 32 + 20]);
        stream.extend_from_slice(b"\x1b[35;1;2M\r");
        let expected = same_at_every_split(&stream);
        assert_eq!(expected.len(), 7, "{expected:?}");
        // a report cut by a pause is not a click: Esc and the rest as keys
        let mut p = InputParser::new();
        assert!(p.feed(b"\x1b[<0;1").is_empty());
        assert_eq!(
            codes(&p.flush()),
            [
                KeyCode::Esc,
                KeyCode::Char('['),
                KeyCode::Char('<'),
                KeyCode::Char('0'),
                KeyCode::Char(';'),
                KeyCode::Char('1')
            ]
        );
    }
}

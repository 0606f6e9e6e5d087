//! The 16 named colours written as the classic SGR codes. crossterm writes every colour,
//! even ratatui's named ones (`Color::Red`), as a 256-palette code (`ESC[38;5;9m`), which a
//! terminal that knows only 16 colours (`xterm-16color`, the Linux console, old `screen`)
//! may not read. [`Ansi16Writer`] sits between the backend and stdout and rewrites the
//! palette's first 16 entries to the codes every colour terminal reads (30-37 and 90-97
//! for the foreground, 40-47 and 100-107 for the background); they mean the same colours,
//! so it is on at every depth. Other codes pass unchanged.

use std::io::{self, Write};

/// The escape character that starts a control sequence.
const ESC: u8 = 0x1b;

/// Longer sequences than this are not crossterm's colour codes: passed on as they are.
const MAX_SEQUENCE: usize = 64;

/// The parameters of one SGR sequence (between `ESC[` and `m`) with each 256-palette
/// colour below 16 as its classic code: `38;5;9` -> `91`, `48;5;1` -> `41`. A 256-palette
/// colour from 16 up and a 24-bit one (`38;2;r;g;b`) are kept whole, so that their numbers
/// are never read as codes of their own.
pub fn ansi16_params(params: &str) -> String {
    let tokens: Vec<&str> = params.split(';').collect();
    let mut out: Vec<String> = Vec::with_capacity(tokens.len());
    let mut i = 0;
    while i < tokens.len() {
        let palette = tokens.get(i + 2).and_then(|n| n.parse::<u8>().ok());
        let kept = match (tokens[i], tokens.get(i + 1).copied(), palette) {
            ("38", Some("5"), Some(n)) if n < 16 => {
                out.push(classic(30, n));
                i += 3;
                continue;
            }
            ("48", Some("5"), Some(n)) if n < 16 => {
                out.push(classic(40, n));
                i += 3;
                continue;
            }
            ("38" | "48", Some("5"), _) => 3,
            ("38" | "48", Some("2"), _) => 5,
            _ => 1,
        };
        let end = tokens.len().min(i + kept);
        out.extend(tokens[i..end].iter().map(|t| t.to_string()));
        i = end;
    }
    out.join(";")
}

/// The classic code of palette colour `n` (below 16) from `base` (30 foreground, 40
/// background): the bright half (8-15) is 60 further on.
fn classic(base: u16, n: u8) -> String {
    let n = u16::from(n);
    if n < 8 { base + n } else { base + 60 + n - 8 }.to_string()
}

/// A writer that rewrites the 16 named colours' SGR codes (see the module) and passes
/// everything else on. A sequence split over several writes (crossterm writes one in
/// pieces) is held until it is whole.
pub struct Ansi16Writer<W: Write> {
    inner: W,
    /// An escape sequence under way, from its ESC.
    pending: Vec<u8>,
}

impl<W: Write> Ansi16Writer<W> {
    pub fn new(inner: W) -> Self {
        Ansi16Writer {
            inner,
            pending: Vec::new(),
        }
    }

    /// One byte of a sequence under way, into `out` once the sequence ends: an SGR
    /// rewritten, any other passed on.
    fn sequence_byte(&mut self, b: u8, out: &mut Vec<u8>) {
        self.pending.push(b);
        let n = self.pending.len();
        let not_csi = n == 2 && b != b'[';
        let ended = n > 2 && (0x40..=0x7e).contains(&b);
        if not_csi || n > MAX_SEQUENCE || (ended && b != b'm') {
            out.append(&mut self.pending);
        } else if ended {
            let params = String::from_utf8_lossy(&self.pending[2..n - 1]).into_owned();
            out.extend_from_slice(b"\x1b[");
            out.extend_from_slice(ansi16_params(&params).as_bytes());
            out.push(b'm');
            self.pending.clear();
        }
    }
}

impl<W: Write> Write for Ansi16Writer<W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let mut out = Vec::with_capacity(buf.len());
        for &b in buf {
            if !self.pending.is_empty() {
                self.sequence_byte(b, &mut out);
            } else if b == ESC {
                self.pending.push(b);
            } else {
                out.push(b);
            }
        }
        self.inner.write_all(&out)?;
        Ok(buf.len())
    }

    /// Passes a sequence still under way on as it is, so that nothing written is held back
    /// past a flush.
    fn flush(&mut self) -> io::Result<()> {
        let pending = std::mem::take(&mut self.pending);
        self.inner.write_all(&pending)?;
        self.inner.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ratatui::crossterm::queue;
    use ratatui::crossterm::style::{Color, Colors, Print, SetColors, SetForegroundColor};

    #[test]
    fn tui_sgr_named_colours_become_classic_codes() {
        let table = [
            ("38;5;1", "31"),
            ("38;5;9", "91"),
            ("38;5;8", "90"),
            ("38;5;15", "97"),
            ("48;5;0", "40"),
            ("48;5;12", "104"),
            ("38;5;9;48;5;0", "91;40"),
            ("1;38;5;3", "1;33"),
            ("39;49", "39;49"),
            ("0", "0"),
            ("38;5;208", "38;5;208"),
            ("38;2;5;9;1", "38;2;5;9;1"),
            ("38;2;5;9;1;48;5;2", "38;2;5;9;1;42"),
            ("38;5", "38;5"),
        ];
        for (input, expected) in table {
            assert_eq!(ansi16_params(input), expected, "{input}");
        }
    }

    #[test]
    fn tui_sgr_the_writer_rewrites_codes_written_in_pieces() {
        let mut w = Ansi16Writer::new(Vec::new());
        queue!(
            w,
            SetColors(Colors::new(Color::Red, Color::Black)),
            Print("a\x1b[2Jb"),
            SetForegroundColor(Color::DarkGrey),
            SetForegroundColor(Color::AnsiValue(208)),
            SetForegroundColor(Color::Rgb { r: 1, g: 2, b: 3 }),
            SetForegroundColor(Color::Reset),
        )
        .unwrap();
        w.flush().unwrap();
        let text = String::from_utf8(w.inner).unwrap();
        assert_eq!(
            text,
            "\x1b[91;40ma\x1b[2Jb\x1b[90m\x1b[38;5;208m\x1b[38;2;1;2;3m\x1b[39m"
        );
    }
}

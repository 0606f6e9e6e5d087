//! A small terminal for tests that read what a program wrote as a person would see it:
//! enough of the VT100/xterm sequences that crossterm writes (cursor moves, clears, the
//! alternate screen; colours and other modes are read and ignored), with sequences and
//! characters split across writes put back together.
#![allow(dead_code)] // each test file uses some of these

pub struct Screen {
    pub width: usize,
    pub height: usize,
    cells: Vec<Vec<char>>,
    x: usize,
    y: usize,
    pending: Vec<u8>,
    /// Every byte written, in order.
    pub bytes: usize,
    /// How many times the whole screen was cleared.
    pub clears: usize,
    /// Characters written outside the window since the last resize.
    pub outside: usize,
    /// The cursor saved on entering the alternate screen.
    saved: (usize, usize),
}

impl Screen {
    pub fn new(width: usize, height: usize) -> Screen {
        Screen {
            width,
            height,
            cells: vec![vec![' '; width]; height],
            x: 0,
            y: 0,
            pending: Vec::new(),
            bytes: 0,
            clears: 0,
            outside: 0,
            saved: (0, 0),
        }
    }

    /// The window is now this size: blank, as a terminal that reflows nothing.
    pub fn resize(&mut self, width: usize, height: usize) {
        self.width = width;
        self.height = height;
        self.cells = vec![vec![' '; width]; height];
        self.x = 0;
        self.y = 0;
        self.outside = 0;
    }

    /// The screen's lines, trailing blanks cut.
    pub fn text(&self) -> String {
        self.cells
            .iter()
            .map(|row| row.iter().collect::<String>().trim_end().to_string())
            .collect::<Vec<_>>()
            .join("\n")
    }

    pub fn feed(&mut self, bytes: &[u8]) {
        self.bytes += bytes.len();
        self.pending.extend_from_slice(bytes);
        let data = std::mem::take(&mut self.pending);
        let mut i = 0;
        while i < data.len() {
            match self.step(&data[i..]) {
                Some(used) => i += used,
                None => {
                    self.pending = data[i..].to_vec();
                    return;
                }
            }
        }
    }

    fn clear_all(&mut self) {
        for row in &mut self.cells {
            row.fill(' ');
        }
        self.clears += 1;
    }

    /// Reads one thing at the front of `b`: how many bytes it took, or `None` when it is
    /// not whole yet.
    fn step(&mut self, b: &[u8]) -> Option<usize> {
        match b[0] {
            0x1b => self.escape(b),
            b'\r' => {
                self.x = 0;
                Some(1)
            }
            b'\n' => {
                if self.y + 1 < self.height || self.y >= self.height {
                    self.y += 1;
                } else {
                    self.cells.remove(0);
                    self.cells.push(vec![' '; self.width]);
                }
                Some(1)
            }
            0x08 => {
                self.x = self.x.saturating_sub(1);
                Some(1)
            }
            c if c < 0x20 => Some(1),
            _ => {
                let len = match b[0] {
                    0xc0..=0xdf => 2,
                    0xe0..=0xef => 3,
                    0xf0..=0xf7 => 4,
                    _ => 1,
                };
                if b.len() < len {
                    return None;
                }
                let c = std::str::from_utf8(&b[..len])
                    .ok()
                    .and_then(|s| s.chars().next())
                    .unwrap_or('?');
                if self.x >= self.width {
                    // past the right edge: counted, then wrapped as a terminal does
                    self.outside += 1;
                    self.x = 0;
                    self.step(b"\n");
                }
                if self.y < self.height {
                    self.cells[self.y][self.x] = c;
                } else {
                    self.outside += 1;
                }
                self.x += 1;
                Some(len)
            }
        }
    }

    fn escape(&mut self, b: &[u8]) -> Option<usize> {
        let second = *b.get(1)?;
        if second != b'[' {
            return Some(2);
        }
        let end = b[2..].iter().position(|c| (0x40..=0x7e).contains(c))? + 2;
        let params = std::str::from_utf8(&b[2..end]).unwrap_or("");
        let private = params.starts_with('?');
        let nums: Vec<usize> = params
            .trim_start_matches('?')
            .split(';')
            .map(|p| p.parse().unwrap_or(0))
            .collect();
        let n = |i: usize| nums.get(i).copied().filter(|&v| v > 0).unwrap_or(1);
        match b[end] {
            b'H' | b'f' => {
                self.y = n(0) - 1;
                self.x = n(1) - 1;
            }
            b'A' => self.y = self.y.saturating_sub(n(0)),
            b'B' => self.y = (self.y + n(0)).min(self.height.saturating_sub(1)),
            b'C' => self.x += n(0),
            b'D' => self.x = self.x.saturating_sub(n(0)),
            b'G' => self.x = n(0) - 1,
            b'J' => match nums.first().copied().unwrap_or(0) {
                2 | 3 => self.clear_all(),
                _ => {
                    let (x, y) = (self.x, self.y);
                    for (r, row) in self.cells.iter_mut().enumerate().skip(y) {
                        let from = if r == y { x.min(row.len()) } else { 0 };
                        row[from..].fill(' ');
                    }
                }
            },
            b'K' => {
                let (x, y) = (self.x, self.y);
                if let Some(row) = self.cells.get_mut(y) {
                    let from = x.min(row.len());
                    row[from..].fill(' ');
                }
            }
            // the alternate screen: the cursor saved on the way in, restored on the way out
            b'h' if private && nums.contains(&1049) => {
                self.saved = (self.x, self.y);
                self.clear_all();
            }
            b'l' if private && nums.contains(&1049) => {
                self.clear_all();
                (self.x, self.y) = self.saved;
            }
            _ => {}
        }
        Some(end + 1)
    }
}

/// Where the first `width` columns of `text` show `name` as a word (`P1`, not the start of
/// `P12`), as (column, row) from 0.
pub fn word_at(text: &str, name: &str, width: usize) -> Option<(usize, usize)> {
    let word: Vec<char> = name.chars().collect();
    text.lines().enumerate().find_map(|(row, line)| {
        let chars: Vec<char> = line.chars().take(width).collect();
        (0..chars.len().saturating_sub(word.len()))
            .find(|&c| {
                chars[c..c + word.len()] == word[..] && !chars[c + word.len()].is_ascii_digit()
            })
            .map(|col| (col, row))
    })
}

/// A left click at (column, row) from 0 as a terminal sends it in xterm's SGR encoding:
/// the press and the release.
pub fn sgr_click((column, row): (usize, usize)) -> Vec<u8> {
    let (c, r) = (column + 1, row + 1);
    format!("\x1b[<0;{c};{r}M\x1b[<0;{c};{r}m").into_bytes()
}

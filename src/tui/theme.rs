//! Colours and glyphs: 16 ANSI colours at most, none at all under NO_COLOR, and plain
//! ASCII (no box drawing, no blocks) with `--ascii`.

use crate::agent::Controller;
use crate::domain::Colour;
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::border;

/// ASCII borders: `+`, `-`, `|`.
pub const ASCII_BORDER: border::Set = border::Set {
    top_left: "+",
    top_right: "+",
    bottom_left: "+",
    bottom_right: "+",
    vertical_left: "|",
    vertical_right: "|",
    horizontal_top: "-",
    horizontal_bottom: "-",
};

/// ASCII borders of the box under the pointer: `#` all round.
pub const ASCII_POINTER_BORDER: border::Set = border::Set {
    top_left: "#",
    top_right: "#",
    bottom_left: "#",
    bottom_right: "#",
    vertical_left: "#",
    vertical_right: "#",
    horizontal_top: "#",
    horizontal_bottom: "#",
};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Theme {
    /// Colours allowed (false under NO_COLOR).
    pub colour: bool,
    /// Only ASCII glyphs.
    pub ascii: bool,
}

/// Glyphs of the plots and bars.
#[derive(Clone, Copy, Debug)]
pub struct Glyphs {
    pub bar: char,
    pub steps: char,
    pub average: char,
    pub optimal: char,
    /// An episode truncated (length) or with a wrong drop (return).
    pub flagged: char,
    pub share_pi: char,
    pub share_phi: char,
    pub share_q: char,
    pub gauge_done: char,
    pub gauge_todo: char,
    pub spinner: &'static [&'static str],
}

const UNICODE_GLYPHS: Glyphs = Glyphs {
    bar: '█',
    steps: '•',
    average: '─',
    optimal: '═',
    flagged: 'x',
    share_pi: '█',
    share_phi: '▒',
    share_q: '░',
    gauge_done: '█',
    gauge_todo: '░',
    spinner: &["⠋", "⠙", "⠹", "⠸", "⠼", "⠴", "⠦", "⠧", "⠇", "⠏"],
};

const ASCII_GLYPHS: Glyphs = Glyphs {
    bar: '#',
    steps: 'o',
    average: '-',
    optimal: '=',
    flagged: 'x',
    share_pi: '#',
    share_phi: '+',
    share_q: '.',
    gauge_done: '#',
    gauge_todo: '.',
    spinner: &["|", "/", "-", "\\"],
};

/// Whether the character locale is UTF-8: the first of LC_ALL, LC_CTYPE and LANG that is
/// set and not empty decides (POSIX's order); none set is the C locale.
pub fn utf8_locale(vars: [Option<String>; 3]) -> bool {
    vars.into_iter()
        .flatten()
        .find(|v| !v.is_empty())
        .is_some_and(|v| {
            let v = v.to_ascii_lowercase();
            v.contains("utf-8") || v.contains("utf8")
        })
}

impl Theme {
    /// From the environment: NO_COLOR set to anything non-empty turns colour off; a locale
    /// that is not UTF-8 (`LC_ALL=C`) turns ASCII on, as `--ascii` does.
    pub fn from_env(ascii: bool) -> Theme {
        let no_color = std::env::var_os("NO_COLOR").is_some_and(|v| !v.is_empty());
        let var = |name| std::env::var(name).ok();
        Theme {
            colour: !no_color,
            ascii: ascii || !utf8_locale([var("LC_ALL"), var("LC_CTYPE"), var("LANG")]),
        }
    }

    pub fn glyphs(&self) -> &'static Glyphs {
        if self.ascii {
            &ASCII_GLYPHS
        } else {
            &UNICODE_GLYPHS
        }
    }

    pub fn border(&self) -> border::Set<'static> {
        if self.ascii {
            ASCII_BORDER
        } else {
            border::PLAIN
        }
    }

    pub fn pointer_border(&self) -> border::Set<'static> {
        if self.ascii {
            ASCII_POINTER_BORDER
        } else {
            border::DOUBLE
        }
    }

    fn fg(&self, c: Color) -> Style {
        if self.colour {
            Style::default().fg(c)
        } else {
            Style::default()
        }
    }

    /// The style of a thing of this colour.
    pub fn thing(&self, c: Colour) -> Style {
        self.fg(terminal_colour(c))
    }

    pub fn model(&self, c: Controller) -> Style {
        self.fg(match c {
            Controller::Pi => Color::Cyan,
            Controller::Phi => Color::Magenta,
            Controller::Q => Color::Yellow,
            Controller::Teacher => Color::Green,
        })
    }

    pub fn pointer(&self) -> Style {
        self.fg(Color::Yellow).add_modifier(Modifier::BOLD)
    }

    pub fn robot(&self) -> Style {
        self.fg(Color::LightYellow).add_modifier(Modifier::BOLD)
    }

    pub fn title(&self) -> Style {
        self.fg(Color::Cyan).add_modifier(Modifier::BOLD)
    }

    pub fn dim(&self) -> Style {
        self.fg(Color::DarkGray)
    }

    pub fn good(&self) -> Style {
        self.fg(Color::Green)
    }

    pub fn bad(&self) -> Style {
        self.fg(Color::Red).add_modifier(Modifier::BOLD)
    }

    pub fn key(&self) -> Style {
        self.fg(Color::LightCyan).add_modifier(Modifier::BOLD)
    }

    pub fn optimal(&self) -> Style {
        self.fg(Color::Green)
    }

    pub fn average(&self) -> Style {
        self.fg(Color::LightYellow)
    }

    pub fn steps(&self) -> Style {
        self.fg(Color::Gray)
    }
}

/// One of the 16 ANSI colours for each named colour; never-seen colours cycle.
pub fn terminal_colour(c: Colour) -> Color {
    const MAP: [Color; 16] = [
        Color::Red,          // red
        Color::Green,        // green
        Color::Blue,         // blue
        Color::Yellow,       // yellow
        Color::Magenta,      // magenta
        Color::Cyan,         // cyan
        Color::White,        // white
        Color::LightRed,     // orange
        Color::LightMagenta, // purple
        Color::LightRed,     // pink
        Color::Yellow,       // brown
        Color::Gray,         // grey
        Color::DarkGray,     // black (visible on a dark background)
        Color::LightGreen,   // lime
        Color::LightCyan,    // teal
        Color::LightBlue,    // navy
    ];
    MAP[c.0 as usize % MAP.len()]
}

/// A short tag for a colour, so that the room reads without colour: one letter for the
/// named colours (distinct), the number for invented ones (`c20` -> `20`).
pub fn colour_tag(c: Colour) -> String {
    const TAGS: [&str; 16] = [
        "r", "g", "b", "y", "m", "c", "w", "o", "p", "i", "n", "e", "k", "l", "t", "v",
    ];
    match TAGS.get(c.0 as usize) {
        Some(t) => (*t).to_string(),
        None => c.0.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tui_colour_tags_are_distinct() {
        let tags: std::collections::BTreeSet<String> =
            (0..40).map(|i| colour_tag(Colour(i))).collect();
        assert_eq!(tags.len(), 40);
    }

    #[test]
    fn tui_no_colour_means_plain_styles() {
        let t = Theme {
            colour: false,
            ascii: false,
        };
        assert_eq!(t.thing(Colour(0)).fg, None);
        assert_eq!(t.model(Controller::Pi).fg, None);
    }

    #[test]
    fn tui_a_locale_that_is_not_utf8_means_ascii() {
        let v = |s: &str| Some(s.to_string());
        assert!(utf8_locale([None, None, v("C.UTF-8")]));
        assert!(utf8_locale([None, v("en_GB.utf8"), v("C")]));
        assert!(
            !utf8_locale([v("C"), None, v("C.UTF-8")]),
            "LC_ALL decides first"
        );
        assert!(
            utf8_locale([v(""), None, v("de_DE.UTF-8")]),
            "empty is unset"
        );
        assert!(!utf8_locale([None, None, None]), "none set is the C locale");
        assert!(!utf8_locale([None, None, v("POSIX")]));
    }

    #[test]
    fn tui_ascii_glyphs_are_ascii() {
        let t = Theme {
            colour: true,
            ascii: true,
        };
        let g = t.glyphs();
        for c in [
            g.bar,
            g.steps,
            g.average,
            g.optimal,
            g.flagged,
            g.share_pi,
            g.share_phi,
            g.share_q,
            g.gauge_done,
            g.gauge_todo,
        ] {
            assert!(c.is_ascii());
        }
        assert!(g.spinner.iter().all(|s| s.is_ascii()));
        let b = t.border();
        assert!(b.top_left.is_ascii() && b.horizontal_top.is_ascii() && b.vertical_left.is_ascii());
    }
}

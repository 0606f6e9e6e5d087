//! Colours and glyphs: as many colours as the terminal says it shows (true colour, 256,
//! the 16 ANSI colours, or none under NO_COLOR and TERM=dumb), and plain ASCII (no box
//! drawing, no blocks) with `--ascii` or a locale that is not UTF-8.

use crate::agent::Controller;
use crate::domain::Colour;
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::border;
use ratatui::text::Line;
use ratatui::widgets::Block;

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

/// How many colours the terminal shows, as its environment says.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Depth {
    /// No colour: NO_COLOR, or a terminal that shows none (TERM=dumb).
    Mono,
    /// The 16 ANSI colours (ratatui's named colours) and nothing else.
    Ansi16,
    /// The 256-colour palette.
    Indexed256,
    /// 24-bit colour.
    TrueColour,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Theme {
    /// The colours the theme may use.
    pub depth: Depth,
    /// Only ASCII glyphs.
    pub ascii: bool,
}

/// The colour depth the environment's values announce, a pure function so that a table of
/// terminals can test it. NO_COLOR (non-empty) and TERM=dumb mean no colour; then
/// COLORTERM=truecolor or 24bit (what true-colour terminals set) means 24-bit; a TERM
/// naming `256color` (or `direct`, terminfo's 24-bit entries) means that many; anything
/// else (`xterm`, `xterm-16color`, `linux`, `screen`, `vt100`, unset) gets the 16 ANSI
/// colours, which every colour terminal shows.
pub fn colour_depth(term: Option<&str>, colorterm: Option<&str>, no_color: Option<&str>) -> Depth {
    let term = term.unwrap_or("").to_ascii_lowercase();
    let colorterm = colorterm.unwrap_or("").to_ascii_lowercase();
    if no_color.is_some_and(|v| !v.is_empty()) || term == "dumb" {
        Depth::Mono
    } else if colorterm == "truecolor" || colorterm == "24bit" || term.ends_with("-direct") {
        Depth::TrueColour
    } else if term.contains("256color") {
        Depth::Indexed256
    } else {
        Depth::Ansi16
    }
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
    /// From the environment: the colour depth from TERM, COLORTERM and NO_COLOR
    /// ([`colour_depth`]); a locale that is not UTF-8 (`LC_ALL=C`) turns ASCII on, as
    /// `--ascii` does.
    pub fn from_env(ascii: bool) -> Theme {
        let var = |name| std::env::var(name).ok();
        Theme {
            depth: colour_depth(
                var("TERM").as_deref(),
                var("COLORTERM").as_deref(),
                var("NO_COLOR").as_deref(),
            ),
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

    /// The frame of a panel of the screen, titled `title` (a popup's frame is not dim).
    pub fn panel(&self, title: String) -> Block<'static> {
        Block::bordered()
            .border_set(self.border())
            .border_style(self.dim())
            .title(Line::styled(title, self.title()))
    }

    pub fn pointer_border(&self) -> border::Set<'static> {
        if self.ascii {
            ASCII_POINTER_BORDER
        } else {
            border::DOUBLE
        }
    }

    /// The roles' colours are named ANSI colours, which every depth but `Mono` shows (and
    /// the user's palette tunes).
    fn fg(&self, c: Color) -> Style {
        if self.depth == Depth::Mono {
            Style::default()
        } else {
            Style::default().fg(c)
        }
    }

    /// The style of a thing of this colour: the hue itself where the terminal shows it,
    /// the nearest ANSI colour on a 16-colour terminal.
    pub fn thing(&self, c: Colour) -> Style {
        let i = c.0 as usize % ANSI.len();
        match self.depth {
            Depth::Mono => Style::default(),
            Depth::Ansi16 => Style::default().fg(ANSI[i]),
            Depth::Indexed256 => Style::default().fg(Color::Indexed(INDEXED[i])),
            Depth::TrueColour => {
                let (r, g, b) = RGB[i];
                Style::default().fg(Color::Rgb(r, g, b))
            }
        }
    }

    pub fn model(&self, c: Controller) -> Style {
        self.fg(match c {
            Controller::Pi => Color::Cyan,
            Controller::Phi => Color::Magenta,
            Controller::Q => Color::Yellow,
            Controller::Teacher => Color::Green,
        })
    }

    // The styles by role: a view asks for a role by name (`t.bad()`), so that a role's
    // colour is changed here and nowhere else.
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

/// The nearest of the 16 ANSI colours to each named colour, in `Colour`'s order (a few
/// share one); never-seen colours cycle through the list.
const ANSI: [Color; 16] = [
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

/// The same colours in the 256-colour palette's 6x6x6 cube and grey ramp: each its own.
const INDEXED: [u8; 16] = [
    196, 40, 33, 226, 201, 51, 231, 208, 129, 211, 130, 246, 240, 118, 37, 27,
];

/// The same colours in 24 bits (black and navy lightened, to show on a dark background).
const RGB: [(u8, u8, u8); 16] = [
    (230, 40, 40),   // red
    (40, 200, 60),   // green
    (60, 110, 255),  // blue
    (240, 220, 40),  // yellow
    (220, 60, 220),  // magenta
    (40, 210, 220),  // cyan
    (245, 245, 245), // white
    (255, 140, 0),   // orange
    (150, 70, 220),  // purple
    (255, 130, 180), // pink
    (165, 95, 40),   // brown
    (150, 150, 150), // grey
    (95, 95, 95),    // black
    (160, 240, 40),  // lime
    (0, 150, 140),   // teal
    (70, 90, 200),   // navy
];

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
            depth: Depth::Mono,
            ascii: false,
        };
        assert_eq!(t.thing(Colour(0)).fg, None);
        assert_eq!(t.model(Controller::Pi).fg, None);
    }

    #[test]
    fn tui_colour_depth_from_term_colorterm_and_no_color() {
        use Depth::*;
        /// TERM, COLORTERM, NO_COLOR (None: unset) and the depth they mean.
        type Row = (
            Option<&'static str>,
            Option<&'static str>,
            Option<&'static str>,
            Depth,
        );
        let table: [Row; 22] = [
            (Some("xterm-16color"), None, None, Ansi16),
            (Some("xterm"), None, None, Ansi16),
            (Some("linux"), None, None, Ansi16),
            (Some("screen"), None, None, Ansi16),
            (Some("vt100"), None, None, Ansi16),
            (Some("rxvt-unicode"), None, None, Ansi16),
            (None, None, None, Ansi16),
            (Some(""), None, None, Ansi16),
            (Some("xterm-256color"), None, None, Indexed256),
            (Some("screen-256color"), None, None, Indexed256),
            (Some("tmux-256color"), Some(""), None, Indexed256),
            (Some("XTERM-256COLOR"), None, None, Indexed256),
            (Some("xterm-256color"), Some("truecolor"), None, TrueColour),
            (Some("xterm-16color"), Some("24bit"), None, TrueColour),
            (Some("xterm"), Some("TrueColor"), None, TrueColour),
            (Some("xterm-direct"), None, None, TrueColour),
            (Some("xterm-256color"), Some("yes"), None, Indexed256),
            (Some("dumb"), None, None, Mono),
            (Some("dumb"), Some("truecolor"), None, Mono),
            (Some("xterm-256color"), Some("truecolor"), Some("1"), Mono),
            (Some("xterm-16color"), None, Some("yes"), Mono),
            (Some("xterm-256color"), None, Some(""), Indexed256),
        ];
        for (term, colorterm, no_color, depth) in table {
            assert_eq!(
                colour_depth(term, colorterm, no_color),
                depth,
                "TERM={term:?} COLORTERM={colorterm:?} NO_COLOR={no_color:?}"
            );
        }
    }

    #[test]
    fn tui_things_take_the_depth_s_kind_of_colour() {
        let at = |depth| Theme {
            depth,
            ascii: false,
        };
        for i in 0..40 {
            let c = Colour(i);
            assert!(matches!(
                at(Depth::Ansi16).thing(c).fg,
                Some(f) if !matches!(f, Color::Indexed(_) | Color::Rgb(..) | Color::Reset)
            ));
            assert!(matches!(
                at(Depth::Indexed256).thing(c).fg,
                Some(Color::Indexed(_))
            ));
            assert!(matches!(
                at(Depth::TrueColour).thing(c).fg,
                Some(Color::Rgb(..))
            ));
            assert_eq!(at(Depth::Mono).thing(c).fg, None);
        }
        // the 16 named colours are distinct from 256 colours up
        let distinct = |depth| {
            (0..16)
                .map(|i| format!("{:?}", at(depth).thing(Colour(i)).fg))
                .collect::<std::collections::BTreeSet<_>>()
                .len()
        };
        assert_eq!(distinct(Depth::Indexed256), 16);
        assert_eq!(distinct(Depth::TrueColour), 16);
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
            depth: Depth::Ansi16,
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

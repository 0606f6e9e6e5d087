//! The help overlay (`?`): the goal, what pi, Phi, Q, confidence and ties are, in a
//! sentence each, and every key by phase; wrapped to the window and scrolled with the
//! arrows, so that all of it can be read at 60x18.

use crate::agent::ConfidenceKind;
use crate::tui::app::App;
use crate::tui::view::framed;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Widget};

pub struct Help<'a> {
    pub app: &'a App,
}

/// The goal, as the teaching screen states it (on the room's border).
pub const GOAL: &str = "goal: each object into a basket of its colour";
const GOAL_SHORT: &str = "goal: objects into baskets of their colour";

/// The goal in words that fit `width` columns, spaces around.
pub fn goal(width: u16) -> String {
    let fits = |s: &str| s.len() + 2 <= usize::from(width);
    let text = [GOAL, GOAL_SHORT, "goal: sort by colour"]
        .into_iter()
        .find(|s| fits(s))
        .unwrap_or("");
    format!(" {text} ")
}

pub const KEYS: &[(&str, &[(&str, &str)])] = &[
    (
        "Teaching (training episodes)",
        &[
            (
                "arrows",
                "move the pointer to the nearest position that way",
            ),
            (
                "Enter",
                "point: Goto the thing, or Pickup/Drop where the robot is",
            ),
            (
                "click",
                "a thing: the pointer goes there; the pointed one: point",
            ),
            ("p  d", "say Pickup / say Drop"),
            ("a", "let the robot act on its own (the Q-learner)"),
            ("o", "let the oracle teach the rest of the training"),
        ],
    ),
    (
        "After training",
        &[
            ("space", "one decision (the most confident model acts)"),
            ("Enter", "finish the episode"),
            ("r  + -", "run / pause, faster, slower"),
            ("f", "fast-forward 100 episodes (f again stops)"),
            ("t", "teach one more episode, then the models are relearned"),
            (
                "g",
                "the episode plot: steps, or return, against the optimum",
            ),
            ("w", "why: the reasons behind the decision the bars show"),
            (
                "m",
                "the learned formulas and their weights (arrows scroll)",
            ),
            ("Tab", "switch panels on small terminals"),
        ],
    ),
    (
        "The robot asks (--ask-budget N)",
        &[
            ("y", "yes: the option asked about, as your gesture"),
            ("n", "no: then point where the object goes"),
            (
                "Enter",
                "point at the thing under the pointer (or click it)",
            ),
            ("Esc", "let the robot decide (the question still counts)"),
        ],
    ),
    (
        "Always",
        &[
            ("?", "this help (arrows scroll)"),
            (
                "h",
                "history: replay a finished episode (left/right, Home/End, w)",
            ),
            ("s", "save to saves/NAME.toml (each session also autosaves)"),
            ("Esc", "close a window, or quit"),
            ("wheel", "scroll the help, formulas, history; step a replay"),
            ("q  Ctrl-C", "quit (q asks first if the work is not saved)"),
        ],
    ),
];

/// Width of the key column: two spaces, the key, at least one space.
const KEY_WIDTH: usize = 13;

/// The terms, a sentence each; the tie rule is the measure's own.
fn terms(confidence: ConfidenceKind) -> Vec<(&'static str, String)> {
    let tie = format!("the tie is broken {}", confidence.tie_rule());
    vec![
        (
            "pi",
            "a Markov logic model of your gestures: which option (Goto a thing, Pickup, Drop) you would choose here.".into(),
        ),
        (
            "Phi",
            "a model of which thing you would point at here (by its colour and place), with a small learner of what to do with it.".into(),
        ),
        (
            "Q",
            "the robot's own learner: what each option has earned it in rewards (-1 a step, +50 a right drop, -50 a wrong one).".into(),
        ),
        (
            "confidence",
            format!("how sure a model is of its top option at this state (the measure in use: {confidence}); the most sure model acts."),
        ),
        (
            "tie",
            format!("when models are equally sure, {tie}: the bars say chosen (tie)."),
        ),
    ]
}

/// `text` cut into lines of at most `width` characters at spaces (a longer word is cut).
pub fn wrap(text: &str, width: usize) -> Vec<String> {
    let width = width.max(1);
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        let mut word: Vec<char> = word.chars().collect();
        let len = line.chars().count();
        if len > 0 && len + 1 + word.len() > width {
            lines.push(std::mem::take(&mut line));
        } else if len > 0 {
            line.push(' ');
        }
        while line.chars().count() + word.len() > width {
            let room = width - line.chars().count();
            line.extend(word.drain(..room));
            lines.push(std::mem::take(&mut line));
        }
        line.extend(word);
    }
    lines.push(line);
    lines
}

/// Every line of the help, wrapped to `width`.
pub fn lines(app: &App, width: u16) -> Vec<Line<'static>> {
    let t = &app.theme;
    let width = usize::from(width);
    let mut out = Vec::new();
    let entry = |out: &mut Vec<Line<'static>>, key: &str, text: &str| {
        for (i, l) in wrap(text, width.saturating_sub(KEY_WIDTH))
            .into_iter()
            .enumerate()
        {
            let key = if i == 0 { key } else { "" };
            out.push(Line::from(vec![
                Span::styled(format!("  {key:<w$} ", w = KEY_WIDTH - 3), t.key()),
                Span::raw(l),
            ]));
        }
    };
    let section = |out: &mut Vec<Line<'static>>, title: &str| {
        out.push(Line::styled(title.to_string(), t.title()))
    };
    section(&mut out, "The goal");
    let goal = "The robot must put each object into a basket of its colour. You teach it the first episodes; then it decides alone, by the most confident of three models:";
    out.extend(wrap(goal, width).into_iter().map(Line::raw));
    for (term, text) in terms(app.session.config().confidence) {
        entry(&mut out, term, &text);
    }
    for (title, keys) in KEYS {
        section(&mut out, title);
        for (k, what) in *keys {
            entry(&mut out, k, what);
        }
    }
    section(&mut out, "The room");
    let legend = "Objects O1r, baskets B1g, the robot @ (@ has O1r: it carries O1); the letter after the name is the colour; . is an empty position. The pointer's box has a double border (ASCII: #).";
    out.extend(wrap(legend, width).into_iter().map(Line::raw));
    out
}

impl Widget for Help<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let t = &self.app.theme;
        let inner = framed(area, buf, "Help (? or Esc closes)", t);
        let lines = lines(self.app, inner.width);
        let total = lines.len() as u16;
        let top = self.app.scroll.min(total.saturating_sub(inner.height));
        if total > inner.height {
            let shown = format!(
                " arrows scroll: {}-{} of {total} ",
                top + 1,
                (top + inner.height).min(total)
            );
            Block::new()
                .title_bottom(Line::styled(shown, t.key()).right_aligned())
                .render(
                    Rect {
                        x: area.x + 1,
                        width: area.width.saturating_sub(2),
                        ..area
                    },
                    buf,
                );
        }
        Paragraph::new(lines).scroll((top, 0)).render(inner, buf);
    }
}

#[cfg(test)]
mod tests {
    use super::wrap;

    #[test]
    fn tui_help_text_wraps_at_spaces() {
        assert_eq!(wrap("a bb ccc dd", 6), ["a bb", "ccc dd"]);
        assert_eq!(wrap("abcdefgh ij", 3), ["abc", "def", "gh", "ij"]);
        assert_eq!(wrap("", 5), [""]);
    }
}

//! Stepping back: the history of finished episodes (`h`), one episode replayed step by
//! step (the room then, every model's distribution and confidence, the winner, the
//! reward, the teacher's gesture read both ways), and why a decision went as it did (`w`).

use crate::agent::{EpisodeRow, Why};
use crate::tui::app::App;
use crate::tui::view::bars::ConfidenceBars;
use crate::tui::view::help::wrap;
use crate::tui::view::room::RoomView;
use crate::tui::view::{framed, put};
use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Widget};

/// The model that chose most of an episode's options (the teacher for a taught one).
fn mostly(row: &EpisodeRow) -> &'static str {
    if row.phase == crate::agent::Phase::Train {
        return "teacher";
    }
    let shares = [
        (row.frac_pi, "pi"),
        (row.frac_phi, "Phi"),
        (row.frac_q, "Q"),
    ];
    shares
        .iter()
        .fold(shares[0], |best, &s| if s.0 > best.0 { s } else { best })
        .1
}

/// The history's columns: their widths (ep, phase, return, optimal, wrong, steps/opt,
/// cut) and headers, the full ones when the window is wide enough, else short ones.
struct Columns {
    widths: [usize; 7],
    names: [&'static str; 8],
}

const WIDE: Columns = Columns {
    widths: [5, 5, 6, 7, 5, 9, 3],
    names: [
        "ep",
        "phase",
        "return",
        "optimal",
        "wrong",
        "steps/opt",
        "",
        "mostly",
    ],
};
const NARROW: Columns = Columns {
    widths: [4, 5, 4, 4, 5, 7, 3],
    names: ["ep", "phase", "ret", "opt", "wrong", "steps", "", "mostly"],
};

impl Columns {
    /// The columns that fit `width` (two columns of the selection mark, then the table).
    fn for_width(width: usize) -> &'static Columns {
        let wide = 2 + WIDE.widths.iter().map(|w| w + 1).sum::<usize>() + "teacher".len();
        if width >= wide { &WIDE } else { &NARROW }
    }

    fn header(&self) -> String {
        let [ep, phase, ret, opt, wrong, steps, cut] = self.widths;
        let n = self.names;
        format!(
            "  {:>ep$} {:<phase$} {:>ret$} {:>opt$} {:>wrong$} {:^steps$} {:<cut$} {}",
            n[0], n[1], n[2], n[3], n[4], n[5], n[6], n[7]
        )
    }

    /// A row of the history: return and wrong drops first, steps beside them; returns are
    /// whole numbers, as everywhere else.
    fn row(&self, row: &EpisodeRow) -> String {
        let [ep, phase, ret, opt, wrong, steps, cut] = self.widths;
        // the slash under the header's (`steps/opt`), else in the middle of the column
        let left = self.names[5].find('/').unwrap_or((steps - 1) / 2);
        let right = steps - 1 - left;
        format!(
            "{:>ep$} {:<phase$} {:>ret$.0} {:>opt$.0} {:>wrong$} {:>left$}/{:<right$} {:<cut$} {}",
            row.episode + 1,
            row.phase.to_string(),
            row.ret,
            row.optimal_return,
            row.wrong_drops,
            row.steps,
            row.optimal_steps,
            if row.truncated { "cut" } else { "" },
            mostly(row)
        )
    }
}

pub struct History<'a> {
    pub app: &'a App,
    pub wrong_only: bool,
    pub selected: usize,
}

impl Widget for History<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let t = &self.app.theme;
        let title = if self.wrong_only {
            "History: episodes with a wrong drop (x: all)"
        } else {
            "History of episodes (x: only wrong drops)"
        };
        let inner = framed(area, buf, title, t);
        let rows = self.app.history_rows(self.wrong_only);
        let columns = Columns::for_width(usize::from(inner.width));
        let mut lines = vec![Line::styled(columns.header(), t.dim())];
        if rows.is_empty() {
            lines.push(Line::raw("No episode with a wrong drop: x lists them all."));
        }
        let room = usize::from(inner.height.saturating_sub(3)).max(1);
        let first = self.selected.saturating_sub(room - 1);
        for (i, row) in rows.iter().enumerate().skip(first).take(room) {
            let text = columns.row(row);
            let replayable = self.app.session.trace(row.episode).is_some();
            let mark = if !replayable { "  -" } else { "" };
            lines.push(if i == self.selected {
                Line::styled(format!("> {text}{mark}"), t.pointer())
            } else if row.wrong_drops > 0 || row.truncated {
                Line::styled(format!("  {text}{mark}"), t.bad())
            } else {
                Line::raw(format!("  {text}{mark}"))
            });
        }
        let filter = if self.wrong_only {
            ["all episodes", "all"]
        } else {
            ["wrong drops only", "wrong only"]
        };
        let long = [
            ("arrows", "choose"),
            ("Enter", "replay"),
            ("x", filter[0]),
            ("Esc", "back to the session"),
        ];
        let short = [
            ("arrows", "choose"),
            ("Enter", "replay"),
            ("x", filter[1]),
            ("Esc", "back"),
        ];
        let width: usize = long.iter().map(|(k, w)| k.len() + w.len() + 3).sum();
        let chosen = if width <= usize::from(inner.width) + 2 {
            long
        } else {
            short
        };
        let mut spans = Vec::new();
        for (i, (k, what)) in chosen.iter().enumerate() {
            if i > 0 {
                spans.push(Span::raw("  "));
            }
            spans.push(Span::styled(*k, t.key()));
            spans.push(Span::raw(format!(" {what}")));
        }
        let keys = Line::from(spans);
        Paragraph::new(lines).render(inner, buf);
        let bottom = Rect {
            y: inner.bottom().saturating_sub(1),
            height: 1,
            ..inner
        };
        Paragraph::new(keys).render(bottom, buf);
    }
}

pub struct Replay<'a> {
    pub app: &'a App,
}

impl Widget for Replay<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let app = self.app;
        let t = &app.theme;
        let Some((trace, k)) = app.replayed() else {
            return;
        };
        let steps = trace.replay();
        let Some(r) = steps.get(k) else { return };
        let row = app.session.history().get(trace.episode as usize);
        let head = format!(
            "Replay of episode {}{}",
            trace.episode + 1,
            row.map_or(String::new(), |h| format!(
                ": return {:.0}, {} wrong",
                h.ret, h.wrong_drops
            ))
        );
        let title = crate::tui::view::fitting(
            usize::from(area.width.saturating_sub(4)),
            &[
                format!("{head} (left/right, Home/End; w why; Esc back)"),
                format!("{head} (w why; Esc back)"),
                head.clone(),
                format!("Replay of episode {}", trace.episode + 1),
            ],
        );
        let inner = framed(area, buf, &title, t);
        let mut text = r.describe(k, steps.len());
        let why = app.replay_why.then_some(app.why.as_ref());
        let width = usize::from(inner.width.max(1));
        match why {
            Some(Some(w)) => text.extend(why_lines(w, width)),
            Some(None) => text.push("nothing to explain: the teacher chose".into()),
            None => {}
        }
        let wrapped: Vec<String> = text.iter().flat_map(|l| wrap(l, width)).collect();
        let below = (wrapped.len() as u16).min(inner.height.saturating_sub(6));
        let [top, bottom] =
            Layout::vertical([Constraint::Min(5), Constraint::Length(below)]).areas(inner);
        let side = (top.width * 2 / 5).clamp(24, 40).min(top.width / 2);
        let [room, bars] =
            Layout::horizontal([Constraint::Min(10), Constraint::Length(side)]).areas(top);
        let block = t.panel(" the room before the step ".into());
        let room_inner = block.inner(room);
        block.render(room, buf);
        RoomView {
            state: &r.before,
            layout: app.session.layout(),
            pointer: None,
            theme: t,
        }
        .render(room_inner, buf);
        ConfidenceBars {
            decision: r.step.decision.as_ref(),
            state: &r.before,
            theme: t,
            confidence: app.session.config().confidence,
            none: taught(r),
        }
        .render(bars, buf);
        for (i, line) in wrapped.iter().take(usize::from(bottom.height)).enumerate() {
            let style = if r.wrong_drop && i == 0 {
                t.bad()
            } else {
                ratatui::style::Style::default()
            };
            put(buf, bottom, bottom.x, bottom.y + i as u16, line, style);
        }
    }
}

/// The bars' panel at a step without a decision: what the teacher did there (no model
/// decided a taught step), or why else there was none.
fn taught(r: &crate::agent::ReplayStep) -> String {
    let action = r.step.action.describe(&r.before);
    match r.step.gesture {
        Some(crate::instruct::Instruction::Point(x)) => format!(
            "Taught: the teacher pointed at {}, read as {action}. No model decided.",
            r.before.thing_name(x)
        ),
        Some(crate::instruct::Instruction::Say(w)) => {
            format!("Taught: the teacher said {w:?}, read as {action}. No model decided.")
        }
        None if r.step.chosen_by == crate::agent::Controller::Teacher => {
            format!("Taught: the teacher chose {action}. No model decided.")
        }
        None => format!(
            "{action} by {}, with no decision recorded.",
            r.step.chosen_by
        ),
    }
}

/// The explanation's lines, wrapped to `width`.
fn why_lines(why: &Why, width: usize) -> Vec<String> {
    why.lines().iter().flat_map(|l| wrap(l, width)).collect()
}

/// `w`: why the decision at the current state goes as it does.
pub struct WhyPanel<'a> {
    pub app: &'a App,
}

impl Widget for WhyPanel<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let t = &self.app.theme;
        let inner = framed(area, buf, "Why (w or Esc closes)", t);
        let width = usize::from(inner.width.max(1));
        let mut lines: Vec<Line> = Vec::new();
        if let (Some(asked), Some(view)) = (&self.app.asked, &self.app.decision) {
            let q = &asked.question;
            let text = format!("The robot asks: {}", asked.text());
            lines.extend(
                wrap(&text, width)
                    .into_iter()
                    .map(|l| Line::styled(l, t.key())),
            );
            let doubt = format!("In doubt: {}.", q.doubt(view));
            lines.extend(wrap(&doubt, width).into_iter().map(Line::raw));
            lines.push(Line::raw(""));
        }
        match &self.app.why {
            Some(w) => lines.extend(why_lines(w, width).into_iter().map(Line::raw)),
            None => lines.push(Line::raw("No decision to explain here.")),
        }
        Paragraph::new(lines).render(inner, buf);
    }
}

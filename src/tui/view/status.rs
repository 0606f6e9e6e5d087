//! The title, the status line, the message line, the key hint, the teaching side panel
//! and the learning popup.

use crate::agent::{Controller, Phase};
use crate::tui::app::{App, Mode, Tab, per_second};
use crate::tui::view::framed;
use crate::tui::view::room::{legend, token};
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Modifier;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Widget, Wrap};

fn who(c: Controller) -> &'static str {
    match c {
        Controller::Teacher => "teacher",
        Controller::Pi => "pi",
        Controller::Phi => "Phi",
        Controller::Q => "Q",
    }
}

pub fn title(app: &App, wide: bool) -> Line<'static> {
    let t = &app.theme;
    let s = &app.session;
    let phase = match app.mode() {
        Mode::Teach => format!(
            "training, teacher: {}",
            if app.oracle_rest {
                "oracle".to_string()
            } else {
                s.teacher().to_string()
            }
        ),
        Mode::Learn => "learning the models".into(),
        Mode::Watch => "after training".into(),
    };
    let mut spans = vec![
        Span::styled(" sorter ", t.title().add_modifier(Modifier::REVERSED)),
        Span::raw(format!(" {} room | {phase} ", s.layout().name)),
    ];
    if app.mode() == Mode::Watch && !wide {
        let tab = |name: &str, on: bool| {
            if on {
                Span::styled(format!("[{name}]"), t.key())
            } else {
                Span::styled(format!(" {name} "), t.dim())
            }
        };
        spans.push(Span::raw("| Tab: "));
        spans.push(tab("room", app.tab == Tab::Room));
        spans.push(tab("plots", app.tab == Tab::Plots));
    }
    Line::from(spans)
}

/// `episode 3 (train) | return -4 of 141, wrong drops 0 | step 4, optimal 11 | last Goto(O2) by teacher, reward -1 | ...`
pub fn status_line(app: &App, width: u16) -> Line<'static> {
    let s = &app.session;
    let (d_pi, d_phi) = s.dataset_sizes();
    let short = width < 120;
    // below 70 columns: `R 46/141 W0` for return and wrong drops, `6/12` for step/optimal,
    // `128/s`
    let tiny = width < 70;
    let mut spans = episode_spans(app, short, tiny);
    spans.extend(last_step_spans(app, short, tiny));
    // below 70 columns the dataset sizes give way to the return (the side panel has them)
    if short && !tiny {
        spans.push(Span::raw(format!(" | D {d_pi}/{d_phi}")));
    } else if !short {
        spans.push(Span::raw(format!(" | D_pi {d_pi} D_Phi {d_phi}")));
    }
    if app.running || app.automatic_teacher() && app.mode() == Mode::Teach {
        let state = if app.running { "running" } else { "paused" };
        spans.push(Span::raw(if tiny {
            format!(" | {}/s", app.steps_per_second())
        } else {
            format!(" | {} {state}", per_second(app.steps_per_second()))
        }));
    }
    Line::from(spans)
}

/// The episode, its return and wrong drops, and its step beside the optimum, in fewer
/// words on `short` and `tiny` widths.
fn episode_spans(app: &App, short: bool, tiny: bool) -> Vec<Span<'static>> {
    let e = app.episode_shown();
    let (ret, best, wrong) = (e.ret, e.optimal_return, e.wrong_drops);
    let (episode, phase) = (e.episode + 1, e.phase);
    let (steps, optimal) = (e.steps, e.optimal_steps);
    // return and wrong drops first (steps cannot see a drop into the wrong basket)
    let (head, wrong_text, tail) = if tiny {
        (
            format!(" {episode} {phase} | R {ret}/{best} "),
            format!("W{wrong}"),
            format!(" {steps}/{optimal} | "),
        )
    } else if short {
        (
            format!(" ep {episode} {phase} | ret {ret}/{best}, "),
            format!("{wrong} wrong"),
            format!(" | {steps}/{optimal} steps | "),
        )
    } else {
        (
            format!(" episode {episode} ({phase}) | return {ret} of {best}, "),
            format!("wrong drops {wrong}"),
            format!(" | step {steps}, optimal {optimal} | "),
        )
    };
    let wrong_style = if wrong > 0 {
        app.theme.bad()
    } else {
        ratatui::style::Style::default()
    };
    vec![
        Span::raw(head),
        Span::styled(wrong_text, wrong_style),
        Span::raw(tail),
    ]
}

/// The last step: its action, who chose it and its reward.
fn last_step_spans(app: &App, short: bool, tiny: bool) -> Vec<Span<'static>> {
    let t = &app.theme;
    let Some(last) = &app.last else {
        return vec![Span::raw("last -")];
    };
    let style = if last.reward > 0.0 {
        t.good()
    } else if last.reward <= -50.0 {
        t.bad()
    } else {
        ratatui::style::Style::default()
    };
    let mut spans = vec![
        Span::raw(if short {
            format!("{} by ", last.action)
        } else {
            format!("last {} by ", last.action)
        }),
        Span::styled(who(last.by), t.model(last.by)),
        Span::raw(if short { " " } else { ", reward " }),
        Span::styled(format!("{:+}", last.reward), style),
    ];
    if last.wrong_drop && !tiny {
        spans.push(Span::styled(" wrong basket", t.bad()));
    }
    spans
}

/// The message, or the fast-forward gauge while it runs; led by what Enter will do when
/// `enter_hint` (the teaching panel that says it is not on screen).
pub fn message_line(app: &App, width: u16, enter_hint: bool) -> Line<'static> {
    let t = &app.theme;
    if let Some(ff) = app.fast_forward {
        let label = format!(" fast-forward {}/{} episodes ", ff.done, ff.total);
        let bar_w = (width as usize).saturating_sub(label.len() + 4).min(50);
        return Line::from(vec![
            Span::styled(label, t.key()),
            Span::raw("["),
            Span::styled(
                gauge(ff.done as f64 / ff.total.max(1) as f64, bar_w, app),
                t.good(),
            ),
            Span::raw("]"),
        ]);
    }
    if enter_hint && app.held.is_none() {
        let hint = format!(
            " Enter = {}",
            app.enter_preview().unwrap_or_else(|| "nothing here".into())
        );
        let rest = (width as usize).saturating_sub(hint.chars().count() + 3);
        let mut spans = vec![Span::styled(hint, t.key())];
        if !app.message.is_empty() && rest >= 8 {
            spans.push(Span::raw(" | "));
            spans.push(Span::styled(
                shorten(&app.message, rest),
                if app.alerting() { t.bad() } else { t.average() },
            ));
        }
        return Line::from(spans);
    }
    Line::styled(
        format!(
            " {}",
            shorten(&app.message, (width as usize).saturating_sub(1))
        ),
        if app.alerting() { t.bad() } else { t.average() },
    )
}

/// `text` in at most `width` characters, cut at a word with `...` when it is longer.
fn shorten(text: &str, width: usize) -> String {
    if text.chars().count() <= width {
        return text.to_string();
    }
    if width < 4 {
        return text.chars().take(width).collect();
    }
    let room = width - 3;
    let head: String = text.chars().take(room).collect();
    let cut = match head.rfind(' ') {
        Some(i) if i > 0 => head[..i].trim_end_matches([',', ':', ';']).to_string(),
        _ => head,
    };
    format!("{cut}...")
}

/// A text gauge: `####....` (or blocks).
pub fn gauge(fraction: f64, width: usize, app: &App) -> String {
    let g = app.theme.glyphs();
    let done = ((fraction.clamp(0.0, 1.0) * width as f64).round() as usize).min(width);
    let mut s: String = std::iter::repeat_n(g.gauge_done, done).collect();
    s.extend(std::iter::repeat_n(g.gauge_todo, width - done));
    s
}

/// The key legends below 100 columns.
const COMPACT_WATCH_KEYS: [(&str, &str); 10] = [
    ("spc", "step"),
    ("Ent", "episode"),
    ("r", "run"),
    ("+-", "speed"),
    ("f", "ff"),
    ("t", "teach"),
    ("g", "plot"),
    ("m", "formulas"),
    ("?", "help"),
    ("q", "quit"),
];
const COMPACT_TEACH_KEYS: [(&str, &str); 8] = [
    ("arrows", "move"),
    ("Enter", "point"),
    ("p", "pickup"),
    ("d", "drop"),
    ("a", "act"),
    ("o", "oracle"),
    ("?", "help"),
    ("q", "quit"),
];
/// The keys that answer the robot's question.
const ASKED_KEYS: [(&str, &str); 7] = [
    ("y", "yes"),
    ("n", "no"),
    ("Esc", "robot decides"),
    ("Ent", "point"),
    ("arrows", "move"),
    ("?", "help"),
    ("q", "quit"),
];
const ASKED_KEYS_WIDE: [(&str, &str); 7] = [
    ("y", "yes, do it"),
    ("n", "no, I point"),
    ("Esc", "let the robot decide"),
    ("Enter", "point"),
    ("arrows", "move"),
    ("?", "help"),
    ("q", "quit"),
];
/// The same keys in shorter words, for the narrowest terminals.
const NARROW_TEACH_KEYS: [(&str, &str); 8] = [
    ("arrows", "move"),
    ("Ent", "point"),
    ("p", "pick"),
    ("d", "drop"),
    ("a", "act"),
    ("o", "oracle"),
    ("?", "help"),
    ("q", "quit"),
];
/// The order in which teaching keys leave a line too narrow for all (`?` never does: the
/// help lists them all).
const TEACH_DROPPED_FIRST: [&str; 5] = ["a", "q", "o", "d", "p"];

pub fn hint_line(app: &App, width: u16) -> Line<'static> {
    let t = &app.theme;
    // `r` says what it will do: pause while running
    let r = |keys: &[(&'static str, &'static str)]| -> Vec<(&'static str, &'static str)> {
        keys.iter()
            .map(|&(k, what)| match k {
                "r" if app.running => ("r", "pause"),
                "r" => ("r", "run"),
                _ => (k, what),
            })
            .collect()
    };
    if let Some(asked) = &app.asked {
        // y names the option it takes when the question does not (a Goto's basket)
        let q = &asked.question;
        let yes = match q.about {
            crate::domain::Action::Drop => None,
            a => Some(a.describe(&q.at)),
        };
        let mut keys = if width < 100 {
            ASKED_KEYS
        } else {
            ASKED_KEYS_WIDE
        }
        .to_vec();
        if let Some(yes) = &yes {
            keys[0].1 = yes;
        }
        return key_spans(t, &fit(&keys, width), " ");
    }
    if width < 100 && app.mode() == Mode::Watch {
        return key_spans(t, &fit(&r(&COMPACT_WATCH_KEYS), width), " ");
    }
    if width < 100 && app.mode() == Mode::Teach && !app.automatic_teacher() {
        let keys = if keys_width(&COMPACT_TEACH_KEYS) <= usize::from(width) {
            COMPACT_TEACH_KEYS
        } else {
            NARROW_TEACH_KEYS
        };
        let mut keys = keys.to_vec();
        for k in TEACH_DROPPED_FIRST {
            if keys_width(&keys) <= usize::from(width) {
                break;
            }
            keys.retain(|(key, _)| *key != k);
        }
        return key_spans(t, &keys, " ");
    }
    let keys: &[(&str, &str)] = match app.mode() {
        Mode::Teach if app.automatic_teacher() => &[
            ("space", "step"),
            ("r", "run"),
            ("+/-", "speed"),
            ("?", "help"),
            ("q", "quit"),
        ],
        Mode::Teach => &[
            ("arrows", "move"),
            ("Enter", "point"),
            ("p", "pickup"),
            ("d", "drop"),
            ("a", "robot acts"),
            ("o", "oracle teaches rest"),
            ("?", "help"),
            ("q", "quit"),
        ],
        Mode::Learn => &[("?", "help"), ("q", "quit")],
        Mode::Watch => &[
            ("space", "step"),
            ("Enter", "episode"),
            ("r", "run"),
            ("+/-", "speed"),
            ("f", "ff 100"),
            ("t", "teach"),
            ("g", "plot"),
            ("m", "formulas"),
            ("?", "help"),
            ("q", "quit"),
        ],
    };
    key_spans(t, &r(keys), "  ")
}

/// The columns `key_spans` takes for `keys` with a one-space gap.
fn keys_width(keys: &[(&str, &str)]) -> usize {
    1 + keys
        .iter()
        .map(|(k, w)| k.len() + w.len() + 2)
        .sum::<usize>()
}

/// The compact keys that fit in `width`: the last ones before `? help` go first (the
/// help lists them all).
fn fit<'a>(keys: &[(&'a str, &'a str)], width: u16) -> Vec<(&'a str, &'a str)> {
    let mut keys = keys.to_vec();
    while keys_width(&keys) > width as usize && keys.len() > 2 {
        keys.remove(keys.len() - 3);
    }
    keys
}

fn key_spans(t: &crate::tui::theme::Theme, keys: &[(&str, &str)], gap: &str) -> Line<'static> {
    let mut spans = vec![Span::raw(" ")];
    for (k, what) in keys {
        spans.push(Span::styled(k.to_string(), t.key()));
        spans.push(Span::raw(format!(" {what}{gap}")));
    }
    Line::from(spans)
}

/// The panel beside the room while teaching (and learning).
pub fn side_panel(app: &App, area: Rect, buf: &mut Buffer) {
    let t = &app.theme;
    let block = t.panel(" Teaching ".into());
    let inner = block.inner(area);
    block.render(area, buf);
    let mut lines = episode_lines(app);
    let state = app.room();
    if app.held.is_some() {
        lines.push(Line::styled(
            format!("A key starts episode {}.", app.session.episode() + 1),
            t.key(),
        ));
    } else if !app.automatic_teacher() && app.mode() == Mode::Teach {
        lines.extend(pointer_lines(app));
    } else if app.mode() == Mode::Teach {
        lines.push(Line::raw("The teacher points by itself."));
        lines.push(Line::raw("Watch, or r to pause."));
    }
    lines.push(Line::raw(""));
    lines.extend(legend(state, t));
    Paragraph::new(lines)
        .wrap(Wrap { trim: false })
        .render(inner, buf);
}

/// The side panel's head: the episode (the one that just ended while its end is held,
/// else the one under way) with its return and wrong drops first, its steps, the last
/// option, the datasets' sizes.
fn episode_lines(app: &App) -> Vec<Line<'static>> {
    let t = &app.theme;
    let s = &app.session;
    let (d_pi, d_phi) = s.dataset_sizes();
    let train = s.config().train_episodes;
    let heading = |episode: u32, phase: Phase| {
        if phase == Phase::Train && episode < train {
            format!("Training episode {} of {train}", episode + 1)
        } else {
            format!("Episode {} ({phase})", episode + 1)
        }
    };
    let e = app.episode_shown();
    let head = heading(e.episode, e.phase);
    let episode = if e.over {
        format!("{head}: over")
    } else {
        head
    };
    let (ret, best, wrong) = (e.ret, e.optimal_return, e.wrong_drops);
    let (steps, optimal, truncated) = (e.steps, e.optimal_steps, e.truncated);
    let plain = ratatui::style::Style::default();
    vec![
        Line::styled(episode, t.title()),
        Line::from(vec![
            Span::raw(format!("Return {ret} of {best}, ")),
            Span::styled(
                format!("{wrong} wrong"),
                if wrong > 0 { t.bad() } else { plain },
            ),
        ]),
        Line::from(vec![
            Span::raw(format!("Step {steps}, optimal {optimal}")),
            Span::styled(if truncated { ": TRUNCATED" } else { "" }, t.bad()),
        ]),
        match &app.last {
            Some(l) => Line::from(vec![
                Span::raw(format!("Last: {} by ", l.action)),
                Span::styled(who(l.by), t.model(l.by)),
                Span::raw(format!(", {:+}", l.reward)),
                Span::styled(if l.wrong_drop { " (wrong basket)" } else { "" }, t.bad()),
            ]),
            None => Line::raw("Last: -"),
        },
        // in ASCII a `|D_pi|` against the panel's `|` border would read as one more border
        Line::raw(if t.ascii {
            format!("D_pi: {d_pi}   D_Phi: {d_phi}")
        } else {
            format!("|D_pi| {d_pi}   |D_Phi| {d_phi}")
        }),
        Line::raw(""),
    ]
}

/// A human teacher's lines: where the pointer is, what Enter would do, the keys.
fn pointer_lines(app: &App) -> Vec<Line<'static>> {
    let t = &app.theme;
    let positions = &app.session.layout().positions;
    let name = &positions[app.pointer.min(positions.len() - 1)].name;
    let here = match app.pointed_thing() {
        Some(th) => token(app.room(), th),
        None => "nothing".into(),
    };
    let mut lines = vec![
        Line::from(vec![
            Span::styled("Pointer: ", t.pointer()),
            Span::raw(format!("{name} {here}")),
        ]),
        Line::from(vec![
            Span::styled("Enter", t.key()),
            Span::raw(format!(
                " = {}",
                app.enter_preview().unwrap_or_else(|| "nothing here".into())
            )),
        ]),
        Line::raw(""),
    ];
    for (k, what) in [
        ("arrows", "move the pointer"),
        ("Enter", "point, or double-click"),
        ("p / d", "say Pickup / Drop"),
        ("a", "let the robot act"),
        ("o", "oracle teaches the rest"),
    ] {
        lines.push(Line::from(vec![
            Span::styled(format!("{k:<7}"), t.key()),
            Span::raw(what),
        ]));
    }
    lines
}

/// "Learning the models" with the stage, a gauge and a spinner: never a frozen screen.
pub fn learning_popup(app: &App, area: Rect, buf: &mut Buffer) {
    let t = &app.theme;
    let inner = framed(area, buf, "Learning the models", t);
    let (stage, fraction) = match &app.learning {
        Some(l) => (l.stage.clone(), l.fraction),
        None => ("starting".into(), 0.0),
    };
    let spin = t.glyphs().spinner;
    let spinner = spin[(app.ticks as usize) % spin.len()];
    let (d_pi, d_phi) = app.session.dataset_sizes();
    let w = (inner.width as usize).saturating_sub(9);
    let lines = vec![
        Line::raw(format!(
            "{spinner} pi and Phi MLNs from |D_pi| {d_pi}, |D_Phi| {d_phi}"
        )),
        Line::raw(format!("  {stage}")),
        Line::from(vec![
            Span::raw("  "),
            Span::styled(gauge(fraction, w, app), t.good()),
            Span::raw(format!(" {:>3.0}%", fraction * 100.0)),
        ]),
    ];
    Paragraph::new(lines).render(inner, buf);
}

#[cfg(test)]
mod tests {
    use super::{COMPACT_TEACH_KEYS, fit, key_spans, shorten, status_line};
    use crate::tui::{App, Options};

    #[test]
    fn tui_status_line_fits_sixty_columns_while_the_oracle_teaches() {
        let mut o = Options::defaults();
        o.teacher = crate::instruct::TeacherKind::Oracle;
        let mut app = App::new(o);
        for _ in 0..5 {
            crate::tui::update::update(
                &mut app,
                crate::tui::update::Msg::Key(ratatui::crossterm::event::KeyEvent::from(
                    ratatui::crossterm::event::KeyCode::Char(' '),
                )),
            );
        }
        let line = status_line(&app, 60).to_string();
        assert!(line.chars().count() <= 60, "{line}");
        assert!(
            line.contains("by teacher") && line.contains("| R ") && line.contains(" W0 "),
            "{line}"
        );
        let wide = status_line(&app, 120).to_string();
        assert!(
            wide.contains("| return ") && wide.contains("| step ") && wide.contains("D_pi"),
            "{wide}"
        );
        // the return leads the steps
        assert!(wide.find("| return ") < wide.find("| step "), "{wide}");
    }

    #[test]
    fn tui_long_messages_are_cut_at_a_word() {
        let m = "models learned: space takes a decision, r runs, f fast-forwards";
        assert_eq!(shorten(m, 80), m);
        assert_eq!(shorten(m, 40), "models learned: space takes a...");
        assert!(shorten(m, 40).chars().count() <= 40);
        assert_eq!(shorten("abcdefghij", 6), "abc...");
        assert_eq!(shorten("abcdef", 3), "abc");
    }

    #[test]
    fn tui_key_legend_fits_and_keeps_help_and_quit() {
        let keys = COMPACT_TEACH_KEYS;
        assert_eq!(fit(&keys, 80).len(), keys.len());
        let narrow = fit(&keys, 60);
        let theme = crate::tui::theme::Theme::from_env(true);
        let line = key_spans(&theme, &narrow, " ").to_string();
        assert!(line.chars().count() <= 60, "{line}");
        assert_eq!(&narrow[narrow.len() - 2..], &[("?", "help"), ("q", "quit")]);
        assert_eq!(narrow[0], ("arrows", "move"));
        assert_eq!(fit(&keys, 5), [("?", "help"), ("q", "quit")]);
    }
}

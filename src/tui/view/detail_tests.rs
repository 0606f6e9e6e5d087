//! The small things each screen must get right: the history's columns, filter and
//! whole returns, a replayed taught step, the legend's `.`, ASCII borders apart from
//! labels, and reasons of `w` that tell something of the state.

use super::tests::{key, screen, taught_badly, teaching, trained};
use super::*;
use crate::agent::Phase;
use ratatui::crossterm::event::KeyCode;

/// The words of a line with their first and last column, the borders and the selection
/// mark left out.
fn tokens(line: &str) -> Vec<(usize, usize, String)> {
    let mut out = Vec::new();
    let mut word: Option<(usize, String)> = None;
    for (i, c) in line.chars().chain([' ']).enumerate() {
        if c.is_whitespace() || matches!(c, '│' | '|' | '>') {
            if let Some((start, w)) = word.take() {
                out.push((start, i - 1, w));
            }
        } else {
            word.get_or_insert((i, String::new())).1.push(c);
        }
    }
    out
}

#[test]
fn tui_the_history_has_whole_returns_under_headers_over_their_columns() {
    let mut app = taught_badly();
    key(&mut app, KeyCode::Char('h'));
    for (w, h) in [(100, 30), (60, 18)] {
        // the window alone, without the screen behind it
        let area = Rect::new(0, 0, w, h);
        let mut buf = Buffer::empty(area);
        overlay(&app, area, &mut buf);
        let s = buffer_text(&buf);
        let lines: Vec<&str> = s.lines().collect();
        let at = lines
            .iter()
            .position(|l| l.contains(" ep phase "))
            .unwrap_or_else(|| panic!("the header:\n{s}"));
        let header = tokens(lines[at]);
        let names: Vec<&str> = header.iter().map(|t| t.2.as_str()).collect();
        assert_eq!(names.len(), 7, "{names:?}");
        // the second row, not the selected one
        let row = tokens(lines[at + 2]);
        assert_eq!(row.len(), 7, "{}", lines[at + 2]);
        for (i, (h, r)) in header.iter().zip(&row).enumerate() {
            match i {
                // phase and mostly: left-aligned
                1 | 6 => assert_eq!(h.0, r.0, "{} over {}\n{s}", h.2, r.2),
                // steps/optimal: within its header, the slashes one above the other
                5 => {
                    assert!(h.0 <= r.0 && r.1 <= h.1, "{} over {}\n{s}", h.2, r.2);
                    if let (Some(a), Some(b)) = (h.2.find('/'), r.2.find('/')) {
                        assert_eq!(h.0 + a, r.0 + b, "{s}");
                    }
                }
                // numbers: right-aligned, whole
                _ => {
                    assert_eq!(h.1, r.1, "{} over {}\n{s}", h.2, r.2);
                    assert!(r.2.parse::<i64>().is_ok(), "{} is whole\n{s}", r.2);
                }
            }
        }
    }
}

#[test]
fn tui_the_history_footer_offers_the_filter_not_in_force() {
    let mut app = taught_badly();
    key(&mut app, KeyCode::Char('h'));
    for (w, h) in [(100, 30), (60, 18)] {
        let s = screen(&app, w, h);
        assert!(
            s.contains("x wrong drops only") || s.contains("x wrong only"),
            "{s}"
        );
    }
    key(&mut app, KeyCode::Char('x'));
    for (w, h) in [(100, 30), (60, 18)] {
        let s = screen(&app, w, h);
        assert!(s.contains("x all episodes") || s.contains("x all "), "{s}");
        assert!(
            !s.contains("wrong drops only") && !s.contains("wrong only"),
            "{s}"
        );
    }
}

#[test]
fn tui_a_replayed_taught_step_says_what_the_teacher_did() {
    let mut app = taught_badly();
    key(&mut app, KeyCode::Char('h'));
    while app.history_rows(false)[match app.overlay {
        Some(Overlay::History { selected, .. }) => selected,
        _ => unreachable!("the history is open"),
    }]
    .phase
        != Phase::Train
    {
        key(&mut app, KeyCode::Down);
    }
    key(&mut app, KeyCode::Enter);
    let s = screen(&app, 100, 30);
    assert!(s.contains("Taught: the teacher pointed at"), "{s}");
    assert!(
        s.contains("No model decided.") && !s.contains("no decision to take"),
        "{s}"
    );
}

#[test]
fn tui_the_legend_names_the_empty_position() {
    let s = screen(&teaching(false), 100, 30);
    assert!(s.contains(". empty"), "{s}");
    let help: Vec<String> = help::lines(&teaching(false), 200)
        .iter()
        .map(ToString::to_string)
        .collect();
    assert!(
        help.iter().any(|l| l.contains(". is an empty position")),
        "{help:?}"
    );
}

#[test]
fn tui_ascii_borders_never_run_into_labels() {
    for app in [teaching(true), trained(true)] {
        for (w, h) in [(60, 18), (80, 24), (100, 30)] {
            let s = screen(&app, w, h);
            for line in s.lines() {
                // a box's border, the panel's and the next panel's at most, never a label's
                assert!(
                    !line.contains("||||") && !line.contains("|D_pi|"),
                    "`{line}`\n{s}"
                );
            }
        }
    }
    let s = screen(&teaching(true), 100, 30);
    assert!(s.contains("||D_pi: 0   D_Phi: 0"), "{s}");
}

/// An atom comparing a thing with itself in `line` (`colorequal(O1,O1)`).
fn self_comparison(line: &str) -> Option<String> {
    line.split(|c: char| c.is_whitespace() || c == ';')
        .filter_map(|w| {
            let (pred, args) = w.split_once('(')?;
            let args: Vec<&str> = args.trim_end_matches([')', ':', ',']).split(',').collect();
            (args.len() > 1 && args.iter().all(|a| *a == args[0]))
                .then(|| format!("{pred}({})", args.join(",")))
        })
        .next()
}

#[test]
fn tui_why_lists_no_thing_compared_with_itself() {
    let mut app = taught_badly();
    let mut explained = 0;
    for _ in 0..60 {
        key(&mut app, KeyCode::Char('w'));
        if let Some(why) = &app.why {
            explained += 1;
            for line in why.lines() {
                assert_eq!(self_comparison(&line), None, "{line}");
            }
        }
        key(&mut app, KeyCode::Esc);
        key(&mut app, KeyCode::Char(' '));
    }
    assert!(explained > 30, "{explained}");
    assert_eq!(
        self_comparison("- not colorequal(O1,O1): -4.95 for Pickup").as_deref(),
        Some("colorequal(O1,O1)")
    );
}

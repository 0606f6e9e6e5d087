//! Every screen at the design size (80x24) and the minimum (60x18): no word cut, a long
//! form traded for a short one by width, long formulas scrolled sideways.

use super::tests::{key, screen, taught_badly, teaching, trained};
use super::*;
use ratatui::crossterm::event::KeyCode;

/// Every screen the app draws, each in a representative state: its name and the app.
fn screens() -> Vec<(&'static str, App)> {
    let mut out = Vec::new();
    let mut t = teaching(false);
    out.push(("teaching", teaching(false)));
    key(&mut t, KeyCode::Enter);
    key(&mut t, KeyCode::Char('p'));
    out.push(("teaching, after a pickup", t));
    let w = trained(false);
    out.push(("watching", w));
    let mut w = trained(false);
    key(&mut w, KeyCode::Enter);
    out.push(("an episode end", w));
    let mut h = trained(false);
    key(&mut h, KeyCode::Char('?'));
    out.push(("help", h));
    let mut f = trained(false);
    key(&mut f, KeyCode::Char('m'));
    out.push(("formulas", f));
    let mut f = trained(false);
    key(&mut f, KeyCode::Char('w'));
    out.push(("why", f));
    let mut b = taught_badly();
    key(&mut b, KeyCode::Char('h'));
    out.push(("history", b));
    let mut b = taught_badly();
    key(&mut b, KeyCode::Char('h'));
    key(&mut b, KeyCode::Enter);
    out.push(("replay", b));
    let mut s = teaching(false);
    key(&mut s, KeyCode::Char('a'));
    key(&mut s, KeyCode::Char('q'));
    out.push(("quit question", s));
    let mut s = teaching(false);
    key(&mut s, KeyCode::Char('s'));
    out.push(("save", s));
    let at = std::time::SystemTime::UNIX_EPOCH + std::time::Duration::from_secs(1_000_000);
    let summary = |i: u32| crate::save::autosaves::Summary {
        path: format!("saves/autosave/2026-12-25T07-{i:02}-00.toml").into(),
        episode: i * 5,
        modified: Some(at - std::time::Duration::from_secs(u64::from(i) * 1000)),
    };
    let mut o = teaching(false);
    o.overlay = Some(Overlay::Offer {
        save: summary(21),
        at,
    });
    out.push(("resume offer", o));
    let mut l = teaching(false);
    l.overlay = Some(Overlay::Pick {
        saves: (1..=20).map(summary).collect(),
        selected: 3,
        at,
    });
    out.push(("load list", l));
    let mut m = teaching(false);
    m.learning = Some(crate::tui::app::Learning {
        stage: "pi model for Goto: structure search, clause 3 of 12".into(),
        fraction: 0.4,
        relearning: false,
    });
    out.push(("learning popup", m));
    out
}

/// What a screen shows of its own: the window alone when one is open (the screen behind
/// it is cut by the window's frame, as it should be), else the whole screen.
fn own_text(app: &App, w: u16, h: u16) -> String {
    let area = Rect::new(0, 0, w, h);
    let mut buf = Buffer::empty(area);
    if app.overlay.is_some() {
        overlay(app, area, &mut buf);
    } else if app.learning.is_some() {
        status::learning_popup(app, popup(area, 56, 7), &mut buf);
    } else {
        return screen(app, w, h);
    }
    buffer_text(&buf)
}

/// The words (runs of letters and digits) of `text`.
fn words(text: &str) -> std::collections::BTreeSet<String> {
    text.split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(str::to_string)
        .collect()
}

/// The words cut on a screen `width` columns wide, each with its line: a word right
/// against a border (`│`, `┐`, `┘`, `─`, `┤`), in the screen's last column or before an
/// ellipsis (`...`, `…`) that the same screen drawn at 200x60 does not hold as a whole word
/// (`cri` of `critic`), and words run together (`Goto(B3Goto(O1`: a letter or digit, or a
/// `)`, right before a capital that starts no word of the screen at 200x60).
fn cut_words(text: &str, width: usize, whole: &std::collections::BTreeSet<String>) -> Vec<String> {
    let mut cuts = Vec::new();
    for line in text.lines() {
        let chars: Vec<char> = line.chars().collect();
        let word_at = |i: usize| -> String {
            let start = chars[..=i]
                .iter()
                .rposition(|c| !c.is_alphanumeric())
                .map_or(0, |p| p + 1);
            chars[start..=i].iter().collect()
        };
        for (i, c) in chars.iter().enumerate() {
            let next = chars.get(i + 1);
            let at_edge = match next {
                Some(next) => matches!(next, '│' | '┐' | '┘' | '─' | '┤' | '…'),
                None => i + 1 >= width,
            };
            let ellipsis = chars[i + 1..].starts_with(&['.', '.', '.']);
            if c.is_alphabetic() && (at_edge || ellipsis) && !whole.contains(&word_at(i)) {
                cuts.push(format!("`{}` in `{}`", word_at(i), line.trim_end()));
            }
            // a capital glued to what is before it, where the large screen has no such word
            if let Some(&n) = next
                && n.is_uppercase()
                && (c.is_alphanumeric() || *c == ')')
            {
                let end = chars[i + 1..]
                    .iter()
                    .position(|c| !c.is_alphanumeric())
                    .map_or(chars.len(), |p| i + 1 + p);
                let glued = if *c == ')' {
                    None
                } else {
                    Some(word_at(end - 1))
                };
                if glued.as_ref().is_none_or(|w| !whole.contains(w)) {
                    let shown: String = chars[i.saturating_sub(8)..end].iter().collect();
                    cuts.push(format!("run together `{shown}` in `{}`", line.trim_end()));
                }
            }
        }
    }
    cuts
}

#[test]
fn tui_no_screen_cuts_a_word_at_80x24_nor_at_60x18() {
    let mut all = Vec::new();
    for (name, app) in screens() {
        let whole = words(&own_text(&app, 200, 60));
        for (w, h) in [(80u16, 24u16), (60, 18)] {
            for cut in cut_words(&own_text(&app, w, h), usize::from(w), &whole) {
                all.push(format!("{name} at {w}x{h}: {cut}"));
            }
        }
    }
    assert!(all.is_empty(), "{}", all.join("\n"));
}

#[test]
fn tui_long_formulas_scroll_sideways_at_60x18() {
    let mut app = trained(false);
    key(&mut app, KeyCode::Char('m'));
    let s = screen(&app, 60, 18);
    assert!(s.contains("›│") && !s.contains('‹'), "{s}");
    for _ in 0..10 {
        key(&mut app, KeyCode::Right);
    }
    let s = screen(&app, 60, 18);
    assert!(s.contains('‹') && s.contains("colorequal(a,b)"), "{s}");
    key(&mut app, KeyCode::Char('m'));
    key(&mut app, KeyCode::Char('m'));
    assert!(
        !screen(&app, 60, 18).contains('‹'),
        "m opens the formulas at their start"
    );
}

#[test]
fn tui_at_60x18_the_teaching_hint_and_the_key_priorities_stay() {
    let app = teaching(false);
    let s = screen(&app, 60, 18);
    let lines: Vec<&str> = s.lines().collect();
    assert!(lines[16].starts_with(" Enter = Goto(O1)"), "{s}");
    let keys = lines[17];
    for k in [
        "arrows",
        "Ent point",
        "p pick",
        "d drop",
        "o oracle",
        "? help",
        "q quit",
    ] {
        assert!(keys.contains(k), "`{k}` in `{keys}`");
    }
    assert!(!keys.contains("a act"), "`a` goes first: {keys}");
    let wide = screen(&app, 80, 24);
    assert!(wide.contains("a act o oracle ? help q quit"), "{wide}");
}

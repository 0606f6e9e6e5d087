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
    out
}

/// What a screen shows of its own: the window alone when one is open (the screen behind
/// it is cut by the window's frame, as it should be), else the whole screen.
fn own_text(app: &App, w: u16, h: u16) -> String {
    if app.overlay.is_none() {
        return screen(app, w, h);
    }
    let area = Rect::new(0, 0, w, h);
    let mut buf = Buffer::empty(area);
    overlay(app, area, &mut buf);
    buffer_text(&buf)
}

/// The words (runs of letters and digits) of `text`.
fn words(text: &str) -> std::collections::BTreeSet<String> {
    text.split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(str::to_string)
        .collect()
}

/// The words cut on a screen `width` columns wide: a word right against a border (`│`,
/// `┐`, `┘`, `─`, `┤`) or in the screen's last column that the same screen drawn at
/// 200x60 does not hold as a whole word (`cri` of `critic`), each with its line.
fn cut_words(text: &str, width: usize, whole: &std::collections::BTreeSet<String>) -> Vec<String> {
    let mut cuts = Vec::new();
    for line in text.lines() {
        let chars: Vec<char> = line.chars().collect();
        for (i, c) in chars.iter().enumerate() {
            let at_edge = match chars.get(i + 1) {
                Some(next) => matches!(next, '│' | '┐' | '┘' | '─' | '┤'),
                None => i + 1 >= width,
            };
            if !c.is_alphabetic() || !at_edge {
                continue;
            }
            let start = chars[..=i]
                .iter()
                .rposition(|c| !c.is_alphanumeric())
                .map_or(0, |p| p + 1);
            let word: String = chars[start..=i].iter().collect();
            if !whole.contains(&word) {
                cuts.push(format!("`{word}` in `{}`", line.trim_end()));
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

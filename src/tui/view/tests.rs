//! The view's tests: snapshots of every screen (insta, with ratatui's `TestBackend`),
//! the room's boxes at every size, the 16 colours, and no panic at any size.

use super::*;
use crate::instruct::TeacherKind;
use crate::tui::app::Options;
use crate::tui::theme::{Depth, Theme};
use crate::tui::train::train_and_run;
use crate::tui::update::{Msg, update};
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::crossterm::event::{KeyCode, KeyEvent};

pub(super) fn screen(app: &App, w: u16, h: u16) -> String {
    let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
    t.draw(|f| draw(f, app)).unwrap();
    buffer_text(t.backend().buffer())
}

pub(super) fn key(app: &mut App, c: KeyCode) {
    update(app, Msg::Key(KeyEvent::from(c)));
}

pub(super) fn teaching(ascii: bool) -> App {
    let mut app = App::new(Options::defaults());
    app.theme = Theme {
        depth: Depth::Ansi16,
        ascii,
    };
    app
}

pub(super) fn trained(ascii: bool) -> App {
    let mut o = Options::defaults();
    o.teacher = TeacherKind::Oracle;
    let mut app = App::new(o);
    app.theme = Theme {
        depth: Depth::Ansi16,
        ascii,
    };
    train_and_run(&mut app, 12).unwrap();
    key(&mut app, KeyCode::Char(' '));
    key(&mut app, KeyCode::Char(' '));
    app
}

/// Taught by a teacher who points at a wrong target half the time, then 12 episodes
/// alone: the history holds taught episodes with wrong drops.
pub(super) fn taught_badly() -> App {
    let mut o = Options::defaults();
    o.teacher = TeacherKind::Noisy(0.5);
    let mut app = App::new(o);
    app.theme = Theme {
        depth: Depth::Ansi16,
        ascii: false,
    };
    train_and_run(&mut app, 12).unwrap();
    app
}

/// Checks that the screen at 120x40 shows each of `words`, then snapshots it at 120x40 and
/// 80x24 as `NAME_120x40` and `NAME_80x24`.
fn snapshot_wide_and_small(app: &App, name: &str, words: &[&str]) {
    let s = screen(app, 120, 40);
    for w in words {
        assert!(s.contains(w), "`{w}` is not on the screen:\n{s}");
    }
    insta::assert_snapshot!(format!("{name}_120x40"), s);
    insta::assert_snapshot!(format!("{name}_80x24"), screen(app, 80, 24));
}

#[test]
fn tui_snapshot_history_replay_and_why() {
    let mut app = taught_badly();
    let saved = crate::save::to_toml(&app.session);
    key(&mut app, KeyCode::Char('h'));
    let s = screen(&app, 80, 24);
    assert!(s.contains("History of episodes") && s.contains("> "), "{s}");
    insta::assert_snapshot!("history_80x24", s);
    insta::assert_snapshot!("history_120x40", screen(&app, 120, 40));
    key(&mut app, KeyCode::Char('x'));
    let s = screen(&app, 80, 24);
    assert!(s.contains("with a wrong drop"), "{s}");
    // the newest episode with a wrong drop, replayed at its first wrong drop
    key(&mut app, KeyCode::Enter);
    let (trace, _) = app.replayed().expect("a replay is open");
    let drop = trace.replay().iter().position(|r| r.wrong_drop).unwrap();
    let len = trace.steps.len();
    key(&mut app, KeyCode::End);
    for _ in drop..len - 1 {
        key(&mut app, KeyCode::Left);
    }
    snapshot_wide_and_small(
        &app,
        "replay_wrong_drop",
        &["WRONG DROP", "gesture: pointed at"],
    );
    key(&mut app, KeyCode::Esc);
    assert!(matches!(
        app.overlay,
        Some(Overlay::History {
            wrong_only: true,
            ..
        })
    ));
    key(&mut app, KeyCode::Esc);
    assert_eq!(app.overlay, None);
    // replay changed nothing of the session
    assert_eq!(crate::save::to_toml(&app.session), saved);
    key(&mut app, KeyCode::Char('w'));
    snapshot_wide_and_small(&app, "why", &["Why (w or Esc closes)", " won "]);
}

#[test]
fn replaying_a_robot_decision_explains_it() {
    let mut app = taught_badly();
    key(&mut app, KeyCode::Char('h'));
    key(&mut app, KeyCode::Enter);
    key(&mut app, KeyCode::Char('w'));
    let s = screen(&app, 120, 40);
    assert!(
        s.contains("Replay of episode") && s.contains(" won "),
        "{s}"
    );
    insta::assert_snapshot!("replay_decision_why_120x40", s);
}

#[test]
fn tui_snapshot_teaching_screen() {
    let mut app = teaching(false);
    key(&mut app, KeyCode::Enter);
    key(&mut app, KeyCode::Right);
    insta::assert_snapshot!("teaching_100x30", screen(&app, 100, 30));
    insta::assert_snapshot!("teaching_80x24", screen(&app, 80, 24));
}

#[test]
fn tui_snapshot_after_training_with_bars_and_plots() {
    let mut app = trained(false);
    let s = screen(&app, 100, 30);
    assert!(s.contains("*pi*") || s.contains("*Phi*") || s.contains("*Q*"));
    assert!(s.contains("Steps over the optimum") && s.contains("Decisions per model"));
    insta::assert_snapshot!("trained_100x30", s);
    insta::assert_snapshot!("trained_80x24_room", screen(&app, 80, 24));
    key(&mut app, KeyCode::Tab);
    insta::assert_snapshot!("trained_80x24_plots", screen(&app, 80, 24));
    key(&mut app, KeyCode::Char('g'));
    let s = screen(&app, 80, 24);
    assert!(s.contains(" Return minus the optimum g: length ") && s.contains("x wrong drop"));
    insta::assert_snapshot!("trained_80x24_return", s);
}

#[test]
fn tui_snapshot_a_truncated_episode_is_held_and_flagged() {
    let mut o = Options::defaults();
    o.layout.step_cap = 6;
    let mut app = App::new(o);
    app.theme = Theme {
        depth: Depth::Ansi16,
        ascii: false,
    };
    for _ in 0..6 {
        key(&mut app, KeyCode::Char('a'));
    }
    let s = screen(&app, 80, 24);
    assert!(s.contains("episode over: a key goes on"), "{s}");
    assert!(s.contains("Training episode 1 of 6: over"), "{s}");
    assert!(s.contains("Step 6, optimal 12: TRUNCATED"), "{s}");
    assert!(s.contains("A key starts episode 2."), "{s}");
    assert!(
        s.contains("over: TRUNCATED at 6 steps, room unsorted"),
        "{s}"
    );
    insta::assert_snapshot!("truncated_80x24", s);
    // the message in the theme's bad colour (red)
    let mut t = Terminal::new(TestBackend::new(80, 24)).unwrap();
    t.draw(|f| draw(f, &app)).unwrap();
    let cell = &t.backend().buffer()[(2, 22)];
    assert_eq!(Some(cell.fg), app.theme.bad().fg, "{cell:?}");
}

#[test]
fn tui_help_fits_60x18_and_scrolls_to_its_end() {
    for (w, h) in [(60, 18), (80, 24)] {
        let mut app = teaching(false);
        let teaching_screen = screen(&app, w, h);
        assert!(
            teaching_screen.contains(" goal: ") && teaching_screen.contains(" colour "),
            "the goal on the teaching screen:\n{teaching_screen}"
        );
        key(&mut app, KeyCode::Char('?'));
        let first = screen(&app, w, h);
        assert!(first.contains("arrows scroll: 1-"), "{first}");
        let mut seen = first.clone();
        for _ in 0..60 {
            key(&mut app, KeyCode::Down);
            seen.push_str(&screen(&app, w, h));
        }
        assert_eq!(
            app.overlay,
            Some(Overlay::Help),
            "the arrows scroll, not close"
        );
        for term in [
            "  pi ",
            "  Phi ",
            "  Q ",
            "  confidence ",
            "  tie ",
            "critic)",
            "seeded",
        ] {
            assert!(seen.contains(term), "{term} at {w}x{h}");
        }
        let last = screen(&app, w, h);
        assert!(
            last.contains("(ASCII: #)."),
            "the end is reachable:\n{last}"
        );
        if (w, h) == (60, 18) {
            insta::assert_snapshot!("help_60x18", first);
            insta::assert_snapshot!("help_60x18_end", last);
        }
    }
}

#[test]
fn tui_snapshot_the_robot_asks() {
    let mut app = crate::tui::update::asking_tests::asked();
    app.theme = Theme {
        depth: Depth::Ansi16,
        ascii: false,
    };
    let text = app.asked.as_ref().unwrap().text();
    for (w, h) in [(80, 24), (60, 18)] {
        let s = screen(&app, w, h);
        assert!(s.contains(&format!("asks: {text}")), "{w}x{h}:\n{s}");
        assert!(s.contains("y ") && s.contains("Esc"), "{w}x{h}:\n{s}");
    }
    insta::assert_snapshot!("asked_80x24", screen(&app, 80, 24));
    // w: the question and why the robot is in doubt, above the reasons
    key(&mut app, KeyCode::Char('w'));
    let s = screen(&app, 80, 24);
    assert!(s.contains("In doubt: "), "{s}");
    insta::assert_snapshot!("asked_why_80x24", s);
}

#[test]
fn tui_snapshot_help_overlay() {
    let mut app = teaching(false);
    key(&mut app, KeyCode::Char('?'));
    insta::assert_snapshot!("help_100x30", screen(&app, 100, 30));
}

#[test]
fn tui_snapshot_saving_windows() {
    let mut app = teaching(false);
    key(&mut app, KeyCode::Char('a'));
    key(&mut app, KeyCode::Char('q'));
    let s = screen(&app, 80, 24);
    assert!(s.contains("not saved") && s.contains("save, then quit"));
    insta::assert_snapshot!("confirm_quit_80x24", s);
    key(&mut app, KeyCode::Char('s'));
    let s = screen(&app, 60, 18);
    assert!(s.contains("saves/session.toml"));
    insta::assert_snapshot!("save_as_60x18", s);
    let at = std::time::SystemTime::UNIX_EPOCH + std::time::Duration::from_secs(1_000_000);
    app.overlay = Some(crate::tui::app::Overlay::Pick {
        saves: (1..=20)
            .map(|i| crate::save::autosaves::Summary {
                path: format!("saves/s{i:02}.toml").into(),
                episode: i * 5,
                modified: Some(at - std::time::Duration::from_secs(u64::from(i) * 1000)),
            })
            .collect(),
        selected: 17,
        at,
    });
    let s = screen(&app, 80, 24);
    assert!(
        s.contains("> saves/s18.toml  episode 91, 5 h ago"),
        "the selected save stays in view"
    );
    insta::assert_snapshot!("pick_80x24", s);
}

#[test]
fn tui_snapshot_tiny_terminal() {
    let app = teaching(false);
    let s = screen(&app, 40, 10);
    assert!(s.contains("Enlarge the terminal"));
    insta::assert_snapshot!("tiny_40x10", s);
}

#[test]
fn tui_snapshot_ascii_mode() {
    let app = trained(true);
    let s = screen(&app, 100, 30);
    assert!(s.is_ascii(), "non-ASCII glyph in ASCII mode");
    insta::assert_snapshot!("ascii_trained_100x30", s);
    let mut t = teaching(true);
    key(&mut t, KeyCode::Char('?'));
    assert!(screen(&t, 100, 30).is_ascii());
    key(&mut t, KeyCode::Esc);
    let s = screen(&t, 100, 30);
    assert!(s.is_ascii());
    insta::assert_snapshot!("ascii_teaching_100x30", s);
}

/// The text of `r` on a screen drawn by `screen`.
fn cut(screen: &str, r: Rect) -> String {
    screen
        .lines()
        .skip(usize::from(r.y))
        .take(usize::from(r.height))
        .map(|l| {
            let row: String = l
                .chars()
                .skip(usize::from(r.x))
                .take(usize::from(r.width))
                .collect();
            row + "\n"
        })
        .collect()
}

#[test]
fn tui_the_room_never_overlaps_nor_cuts_a_word_from_60x18_to_200x60() {
    let mut apps = Vec::new();
    for layout in ["layouts/classic.toml", "layouts/large.toml"] {
        let mut o = Options::defaults();
        o.layout = crate::domain::Layout::load(std::path::Path::new(layout)).unwrap();
        apps.push(App::new(o.clone()));
        // after training, the robot carrying, objects in baskets
        o.teacher = TeacherKind::Oracle;
        let mut app = App::new(o);
        train_and_run(&mut app, 2).unwrap();
        while app.session.state().carrying().is_none()
            || app
                .session
                .state()
                .objects()
                .all(|x| !app.session.state().in_basket(x))
        {
            key(&mut app, KeyCode::Char(' '));
            app.held = None;
        }
        apps.push(app);
    }
    let mut lists = 0;
    for app in &apps {
        let state = app.session.state();
        for w in (60..=200).step_by(7) {
            for h in (18..=60).step_by(3) {
                let area = Rect::new(0, 0, w, h);
                let p = panels(area, app.mode(), app.tab);
                let inner = Block::bordered().inner(p.room);
                let view = room::RoomView {
                    state,
                    layout: app.session.layout(),
                    pointer: Some(app.pointer),
                    theme: &app.theme,
                };
                if let room::Arrangement::Boxes(boxes) = view.arrange(inner) {
                    for (i, a) in boxes.iter().enumerate() {
                        assert!(
                            inner.contains(a.as_position())
                                && a.right() <= inner.right()
                                && a.bottom() <= inner.bottom(),
                            "{a:?} outside {inner:?} at {w}x{h}"
                        );
                        for b in &boxes[i + 1..] {
                            assert!(!a.intersects(*b), "{a:?} overlaps {b:?} at {w}x{h}");
                        }
                    }
                } else {
                    lists += 1;
                }
                let text = cut(&screen(app, w, h), inner);
                for t in state.things() {
                    let shown = if state.carrying() == Some(t) {
                        format!("@ has {}", room::token(state, t))
                    } else {
                        room::token(state, t)
                    };
                    assert!(text.contains(&shown), "{shown} at {w}x{h}:\n{text}");
                }
                assert!(text.contains('@'), "the robot at {w}x{h}:\n{text}");
            }
        }
    }
    assert!(lists > 0, "the small sizes use the list");
}

#[test]
fn tui_snapshot_both_rooms_at_ssh_sizes() {
    for (layout, ascii) in [("classic", true), ("large", false)] {
        let mut o = Options::defaults();
        o.layout =
            crate::domain::Layout::load(std::path::Path::new(&format!("layouts/{layout}.toml")))
                .unwrap();
        let mut app = App::new(o.clone());
        app.theme.ascii = ascii;
        insta::assert_snapshot!(format!("{layout}_teaching_60x18"), screen(&app, 60, 18));
        o.teacher = TeacherKind::Oracle;
        let mut app = App::new(o);
        app.theme.ascii = ascii;
        train_and_run(&mut app, 2).unwrap();
        while app.session.state().carrying().is_none() {
            key(&mut app, KeyCode::Char(' '));
        }
        insta::assert_snapshot!(format!("{layout}_trained_60x18"), screen(&app, 60, 18));
        insta::assert_snapshot!(format!("{layout}_trained_80x24"), screen(&app, 80, 24));
    }
}

/// One letter per cell for its foreground colour (`.` the default, upper case for the
/// bright half of the 16, `?` for a colour outside them): what a 16-colour snapshot
/// shows beside the text.
fn colour_grid(buf: &Buffer) -> String {
    use ratatui::style::Color::*;
    let mut out = String::new();
    for y in buf.area.top()..buf.area.bottom() {
        for x in buf.area.left()..buf.area.right() {
            out.push(match buf[(x, y)].fg {
                Reset => '.',
                Black => 'k',
                Red => 'r',
                Green => 'g',
                Yellow => 'y',
                Blue => 'b',
                Magenta => 'm',
                Cyan => 'c',
                Gray => 'w',
                DarkGray => 'K',
                LightRed => 'R',
                LightGreen => 'G',
                LightYellow => 'Y',
                LightBlue => 'B',
                LightMagenta => 'M',
                LightCyan => 'C',
                White => 'W',
                Indexed(_) | Rgb(..) => '?',
            });
        }
        out.push('\n');
    }
    out
}

/// The frame drawn at `w` x `h`.
fn frame(app: &App, w: u16, h: u16) -> Buffer {
    let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
    t.draw(|f| draw(f, app)).unwrap();
    t.backend().buffer().clone()
}

/// How many cells use a colour outside the 16 ANSI ones, foreground or background.
fn outside_16(buf: &Buffer) -> usize {
    use ratatui::style::Color::{Indexed, Rgb};
    let outside = |c| matches!(c, Indexed(_) | Rgb(..));
    buf.content()
        .iter()
        .filter(|c| outside(c.fg) || outside(c.bg))
        .count()
}

/// The screen's text and its colour grid, after checking that every cell keeps to
/// the 16 ANSI colours.
fn sixteen_colour_screen(app: &App, w: u16, h: u16) -> String {
    let buf = frame(app, w, h);
    assert_eq!(outside_16(&buf), 0, "colours outside the 16 at {w}x{h}");
    format!("{}\n{}", buffer_text(&buf), colour_grid(&buf))
}

/// An app in the large room, in 16-colour mode.
fn large_16(teacher: TeacherKind) -> App {
    let mut o = Options::defaults();
    o.layout = crate::domain::Layout::load(std::path::Path::new("layouts/large.toml")).unwrap();
    o.teacher = teacher;
    let mut app = App::new(o);
    app.theme = Theme {
        depth: Depth::Ansi16,
        ascii: false,
    };
    app
}

/// The large room in 16-colour mode with the robot carrying: taught O1 with Enter and
/// p, the pointer moved on (a human teacher), or after training (the oracle), stepped
/// until it picks up.
fn large_carrying(teacher: TeacherKind) -> App {
    let mut app = large_16(teacher);
    if teacher == TeacherKind::Human {
        let o1 = app.room().objects().next().unwrap();
        app.pointer = app.room().position(o1);
        key(&mut app, KeyCode::Enter);
        if app.room().carrying().is_none() {
            key(&mut app, KeyCode::Char('p'));
        }
        assert_eq!(app.room().carrying(), Some(o1));
        key(&mut app, KeyCode::Right);
    } else {
        train_and_run(&mut app, 2).unwrap();
        while app.session.state().carrying().is_none() {
            key(&mut app, KeyCode::Char(' '));
        }
    }
    app
}

#[test]
fn tui_the_large_room_keeps_its_boxes_at_80x24_while_the_robot_carries() {
    for teacher in [TeacherKind::Human, TeacherKind::Oracle] {
        let app = large_carrying(teacher);
        let p = panels(Rect::new(0, 0, 80, 24), app.mode(), app.tab);
        let view = room::RoomView {
            state: app.room(),
            layout: app.session.layout(),
            pointer: Some(app.pointer),
            theme: &app.theme,
        };
        let arrangement = view.arrange(Block::bordered().inner(p.room));
        assert!(
            matches!(arrangement, room::Arrangement::Boxes(_)),
            "{teacher:?}: the list at 80x24:\n{}",
            screen(&app, 80, 24)
        );
    }
}

#[test]
fn tui_snapshot_sixteen_colours_room_and_side_panels() {
    // teaching: the room and the teaching panel, the pointer moved, the robot carrying
    let app = large_carrying(TeacherKind::Human);
    insta::assert_snapshot!(
        "large_16_teaching_80x24",
        sixteen_colour_screen(&app, 80, 24)
    );
    // after training: the room with the bars beside it, and every panel at 100x30
    let mut app = large_carrying(TeacherKind::Oracle);
    insta::assert_snapshot!(
        "large_16_trained_80x24",
        sixteen_colour_screen(&app, 80, 24)
    );
    insta::assert_snapshot!(
        "large_16_trained_100x30",
        sixteen_colour_screen(&app, 100, 30)
    );
    for overlay in ['?', 'm'] {
        key(&mut app, KeyCode::Char(overlay));
        sixteen_colour_screen(&app, 100, 30);
        key(&mut app, KeyCode::Esc);
    }
    // the check can fail: from 256 colours up the things take their own hue
    app.theme.depth = Depth::Indexed256;
    assert!(
        outside_16(&frame(&app, 100, 30)) > 0,
        "256 colours are seen"
    );
}

#[test]
fn tui_never_panics_at_any_size() {
    let mut apps = vec![teaching(false), trained(true)];
    let mut help = teaching(false);
    key(&mut help, KeyCode::Char('?'));
    apps.push(help);
    let mut formulas = trained(false);
    key(&mut formulas, KeyCode::Char('m'));
    apps.push(formulas);
    for app in &apps {
        for w in (0..140).step_by(7) {
            for h in (0..50).step_by(3) {
                let _ = screen(app, w, h);
            }
        }
    }
}

/// The lines of the screen at 100x30 that tell the episode: the status line (the room
/// panel and the side panel are checked through the whole screen).
fn status_of(s: &str) -> String {
    s.lines().nth(27).unwrap_or_default().to_string()
}

#[test]
fn tui_one_episode_at_a_time_on_screen_while_teaching() {
    let mut o = Options::defaults();
    o.train_episodes = 6;
    let mut app = App::new(o);
    while app.session.history().len() < 2 || app.held.is_none() {
        if app.held.is_some() {
            key(&mut app, KeyCode::Right);
        }
        let state = *app.session.state();
        match crate::instruct::point_at(
            &state,
            crate::instruct::oracle_action(&state, app.session.layout()),
        ) {
            crate::instruct::Instruction::Point(t) => {
                app.pointer = state.position(t);
                key(&mut app, KeyCode::Enter);
            }
            crate::instruct::Instruction::Say(_) => unreachable!("the oracle points"),
        }
    }
    // the end of episode 2: the panel, the status line and `Last:` all tell it
    let s = screen(&app, 100, 30);
    assert!(s.contains("Training episode 2 of 6: over"), "{s}");
    assert!(s.contains("Last: Drop by teacher, +50"), "{s}");
    let status = status_of(&s);
    assert!(status.starts_with(" ep 2 train | ret "), "{status}\n{s}");
    assert!(status.contains("Drop by teacher +50"), "{status}");
    // the next key that acts on the room: all of them on episode 3, no step yet
    key(&mut app, KeyCode::Right);
    let s = screen(&app, 100, 30);
    assert!(
        s.contains("Training episode 3 of 6") && !s.contains(": over"),
        "{s}"
    );
    assert!(s.contains("Last: -") && !s.contains("+50"), "{s}");
    let status = status_of(&s);
    assert!(status.starts_with(" ep 3 train | ret 0/"), "{status}");
    assert!(status.contains("| last - |"), "{status}");
}

#[test]
fn tui_one_episode_at_a_time_on_screen_after_a_fast_forward() {
    let mut app = trained(false);
    key(&mut app, KeyCode::Char('f'));
    while app.fast_forward.is_some() || app.learning.is_some() {
        for effect in update(&mut app, Msg::Tick) {
            if let crate::tui::update::Effect::Learn(job) = effect {
                let result = job.run(&mut |_, _| {});
                update(&mut app, Msg::Learned(Box::new(result)));
            }
        }
    }
    let held = app.held.clone().expect("the last episode's end is held");
    let ended = held.row.episode + 1;
    // the bars do not propose the next episode's first option under the last room
    let s = screen(&app, 100, 30);
    assert!(s.contains(&format!("Episode {ended} is over")), "{s}");
    assert!(!s.contains("chosen"), "{s}");
    assert!(s.contains("episode over: a key goes on"), "{s}");
    let status = status_of(&s);
    assert!(
        status.starts_with(&format!(" ep {ended} test | ")),
        "{status}"
    );
    let steps = format!(" {}/{} steps ", held.row.steps, held.row.optimal_steps);
    assert!(status.contains(&steps), "{status}");
    // space lets go: the next episode everywhere, its first decision in the bars
    key(&mut app, KeyCode::Char(' '));
    let s = screen(&app, 100, 30);
    assert!(s.contains("chosen") && !s.contains("is over"), "{s}");
    let status = status_of(&s);
    assert!(
        status.starts_with(&format!(" ep {} test | ", ended + 1)),
        "{status}"
    );
    assert!(status.contains("| last - |"), "{status}");
}

//! Pointing with the mouse: a click found by the drawn screen (a position's name where
//! it is drawn) aims and points in both rooms, in boxes and in the list, and the wheel
//! scrolls the windows.

use super::*;
use crate::domain::{Action, Layout};
use crate::instruct::oracle_action;
use crate::tui::app::Options;
use crate::tui::update::{Msg, update};
use crate::tui::view::{self, buffer_text, room::Arrangement};
use ratatui::buffer::Buffer;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};

fn app(layout: Layout) -> App {
    let mut o = Options::defaults();
    o.layout = layout;
    o.train_episodes = 2;
    App::new(o)
}

fn screen_text(app: &App, screen: Rect) -> String {
    let mut buf = Buffer::empty(screen);
    view::render(app, screen, &mut buf);
    buffer_text(&buf)
}

/// Where the screen shows `name` as a word of its own (`P1`, not the `P1` of `P12`)
/// inside `within`, as (column, row).
fn cell_of(text: &str, name: &str, within: Rect) -> Option<(u16, u16)> {
    for (y, line) in text.lines().enumerate() {
        if !(within.top()..within.bottom()).contains(&(y as u16)) {
            continue;
        }
        let chars: Vec<char> = line.chars().take(usize::from(within.right())).collect();
        let word: Vec<char> = name.chars().collect();
        for x in 0..chars.len().saturating_sub(word.len() - 1) {
            let alnum = |i: usize| chars.get(i).is_some_and(|c| c.is_alphanumeric());
            let before = x > 0 && alnum(x - 1);
            let inside = x >= usize::from(within.left());
            if inside && chars[x..x + word.len()] == word[..] && !before && !alnum(x + word.len()) {
                return Some((x as u16, y as u16));
            }
        }
    }
    None
}

fn press(kind: MouseEventKind, (column, row): (u16, u16)) -> MouseEvent {
    MouseEvent {
        kind,
        column,
        row,
        modifiers: KeyModifiers::NONE,
    }
}

/// A left click on the name of `position` where the screen draws it.
fn click_on(app: &mut App, screen: Rect, position: usize) {
    let name = app.session.layout().positions[position].name.clone();
    let text = screen_text(app, screen);
    let room = view::panels(screen, app.mode(), app.tab).room;
    let at =
        cell_of(&text, &name, room).unwrap_or_else(|| panic!("no {name} in the room:\n{text}"));
    update(
        app,
        Msg::Mouse(press(MouseEventKind::Down(MouseButton::Left), at), screen),
    );
}

/// Teaches an episode with clicks alone, each option the oracle's: a click on the thing to
/// go to (a second one where the first only aimed), a click on the robot's own place for
/// Pickup and Drop. Returns the clicks it took, and the gestures (a double click is one).
fn teach_by_clicks(app: &mut App, screen: Rect) -> (u32, u32) {
    let (mut clicks, mut gestures) = (0, 0);
    while app.mode() == Mode::Teach && app.held.is_none() {
        let state = *app.session.state();
        let wanted = oracle_action(&state, app.session.layout());
        let target = match wanted {
            Action::Goto(t) => state.position(t),
            Action::Pickup | Action::Drop => state.position(state.robot_at()),
        };
        let steps = app.session.steps_in_episode();
        let mut tries = 0;
        while app.session.steps_in_episode() == steps && app.held.is_none() {
            click_on(app, screen, target);
            clicks += 1;
            if tries == 0 {
                gestures += 1;
            }
            tries += 1;
            if app.held.is_none() {
                assert_eq!(app.pointer, target, "a click aims at its position");
            }
            assert!(
                tries <= 2,
                "two clicks point at any thing ({wanted:?} at {target}, {screen:?}): {}\n{}",
                app.message,
                screen_text(app, screen)
            );
        }
        let taught = app.session.current_trace().and_then(|t| t.steps.last());
        // the episode's last step ends it: its end is held
        assert!(
            app.held.is_some() || taught.is_some_and(|s| s.action == wanted),
            "the click taught {wanted:?}: {}",
            app.message
        );
    }
    (clicks, gestures)
}

fn arrangement(app: &App, screen: Rect) -> Arrangement {
    let room = view::panels(screen, app.mode(), app.tab).room;
    view::room_view(app).arrange(Rect {
        x: room.x + 1,
        y: room.y + 1,
        width: room.width - 2,
        height: room.height - 2,
    })
}

#[test]
fn tui_clicks_teach_an_episode_in_both_rooms_in_boxes_and_in_the_list() {
    let eight_four = Layout::load(std::path::Path::new("layouts/eight_four.toml")).unwrap();
    // ten positions in a row are a list at 80x24: no box of 8 columns fits ten times
    let mut row = String::from("name = \"row\"\nobjects = 2\nbaskets = 2\n");
    row.push_str(
        "palette = [\"red\", \"green\"]\nstep_cap = 200\n[timing]\nspeed = 2.0\nnoise_sd = 0.1\n",
    );
    for i in 0..10 {
        row.push_str(&format!(
            "[[positions]]\nname = \"P{}\"\nx = {i}.0\ny = 0.0\n",
            i + 1
        ));
    }
    let row = Layout::from_toml(&row, "row.toml").unwrap();
    let mut lists = 0;
    for (layout, screen) in [
        (Layout::classic(), Rect::new(0, 0, 80, 24)),
        (Layout::classic(), Rect::new(0, 0, 120, 40)),
        (Layout::large(), Rect::new(0, 0, 80, 24)),
        (Layout::large(), Rect::new(0, 0, 60, 18)),
        (eight_four, Rect::new(0, 0, 120, 40)),
        (row.clone(), Rect::new(0, 0, 80, 24)),
        (row, Rect::new(0, 0, 60, 18)),
    ] {
        let mut app = app(layout);
        if arrangement(&app, screen) == Arrangement::List {
            lists += 1;
        }
        let (clicks, _) = teach_by_clicks(&mut app, screen);
        let trace = app.session.trace(0).expect("the taught episode");
        assert!(
            trace.steps.iter().all(|s| s.gesture.is_some()),
            "every step taught"
        );
        // at most two clicks per option, one where the pointer already was
        let steps = trace.steps.len() as u32;
        assert!(clicks <= 2 * steps, "{clicks} clicks for {steps} steps");
        assert!(app.held.is_some(), "the episode's end is held");
        // a click lets go of it, and does nothing else
        click_on(&mut app, screen, 0);
        assert!(app.held.is_none());
        assert_eq!(app.session.steps_in_episode(), 0);
    }
    assert!(lists >= 1, "one of the screens shows the room as a list");
}

#[test]
fn tui_a_click_on_nothing_or_while_the_robot_runs_changes_nothing() {
    let mut app = app(Layout::classic());
    let screen = Rect::new(0, 0, 80, 24);
    // the title line and the status line are not the room
    for at in [(0, 0), (10, 22), (79, 23)] {
        update(
            &mut app,
            Msg::Mouse(press(MouseEventKind::Down(MouseButton::Left), at), screen),
        );
        assert_eq!((app.pointer, app.session.steps_in_episode()), (0, 0));
    }
    // a right click and a release are not clicks
    let name_of_p2 = {
        let text = screen_text(&app, screen);
        cell_of(&text, "P2", screen).expect("P2 on screen")
    };
    for kind in [
        MouseEventKind::Down(MouseButton::Right),
        MouseEventKind::Up(MouseButton::Left),
    ] {
        update(&mut app, Msg::Mouse(press(kind, name_of_p2), screen));
        assert_eq!(app.pointer, 0);
    }
    // too small a screen has no room to click
    let tiny = Rect::new(0, 0, 50, 12);
    update(
        &mut app,
        Msg::Mouse(press(MouseEventKind::Down(MouseButton::Left), (5, 5)), tiny),
    );
    assert_eq!(app.pointer, 0);
    // an automatic teacher's room takes no clicks
    let mut o = Options::defaults();
    o.teacher = crate::instruct::TeacherKind::Oracle;
    let mut watched = App::new(o);
    update(
        &mut watched,
        Msg::Mouse(
            press(MouseEventKind::Down(MouseButton::Left), name_of_p2),
            screen,
        ),
    );
    assert_eq!(watched.pointer, 0);
}

#[test]
fn tui_the_wheel_scrolls_the_help_and_a_click_closes_it() {
    let mut app = app(Layout::classic());
    let screen = Rect::new(0, 0, 80, 24);
    update(&mut app, Msg::Key(KeyEvent::from(KeyCode::Char('?'))));
    assert_eq!(app.overlay, Some(Overlay::Help));
    let wheel = |kind| Msg::Mouse(press(kind, (40, 12)), screen);
    update(&mut app, wheel(MouseEventKind::ScrollDown));
    update(&mut app, wheel(MouseEventKind::ScrollDown));
    assert_eq!(app.scroll, 2 * WHEEL_LINES as u16);
    update(&mut app, wheel(MouseEventKind::ScrollUp));
    assert_eq!(app.scroll, WHEEL_LINES as u16);
    update(
        &mut app,
        Msg::Mouse(
            press(MouseEventKind::Down(MouseButton::Left), (40, 12)),
            screen,
        ),
    );
    assert_eq!(app.overlay, None, "a click closes the help");
    assert_eq!(app.session.steps_in_episode(), 0, "and teaches nothing");
    // with no window open the wheel does nothing
    update(&mut app, wheel(MouseEventKind::ScrollDown));
    assert_eq!((app.overlay.clone(), app.pointer), (None, 0));
}

/// The fewest arrow keys from `from` to `to` (each arrow goes to the neighbour the app's
/// arrows go to).
fn arrows_between(app: &App, from: usize, to: usize) -> u32 {
    use crate::tui::geometry::{Dir, neighbour};
    let points = app.points();
    let mut seen = vec![None; points.len()];
    seen[from] = Some(0);
    let mut queue = std::collections::VecDeque::from([from]);
    while let Some(p) = queue.pop_front() {
        for dir in [Dir::Up, Dir::Down, Dir::Left, Dir::Right] {
            if let Some(n) = neighbour(&points, p, dir)
                && seen[n].is_none()
            {
                seen[n] = seen[p].map(|d: u32| d + 1);
                queue.push_back(n);
            }
        }
    }
    seen[to].expect("every position is reachable by the arrows")
}

/// Teaches the whole training (the oracle's options, from the session's own starts) by
/// keys, the fewest arrows to each thing then Enter, `p` and `d` to speak, a key to let go
/// of each episode's end: the keys it took.
fn teach_by_keys(app: &mut App) -> u32 {
    let mut keys = 0;
    let key = |app: &mut App, c: KeyCode| update(app, Msg::Key(KeyEvent::from(c)));
    while app.mode() == Mode::Teach {
        if app.held.is_some() {
            // any key that acts on the room lets go of the end, and does nothing else
            key(app, KeyCode::Right);
            assert!(app.held.is_none());
            keys += 1;
            continue;
        }
        let state = *app.session.state();
        match oracle_action(&state, app.session.layout()) {
            Action::Goto(t) => {
                let to = state.position(t);
                keys += arrows_between(app, app.pointer, to) + 1;
                app.pointer = to;
                key(app, KeyCode::Enter);
            }
            Action::Pickup => {
                keys += 1;
                key(app, KeyCode::Char('p'));
            }
            Action::Drop => {
                keys += 1;
                key(app, KeyCode::Char('d'));
            }
        }
    }
    keys
}

#[test]
fn tui_six_episodes_by_mouse_take_fewer_inputs_than_by_arrows() {
    let six = |layout: &Layout| {
        let mut o = Options::defaults();
        o.layout = layout.clone();
        App::new(o)
    };
    for (layout, screen) in [
        (Layout::classic(), Rect::new(0, 0, 80, 24)),
        (Layout::large(), Rect::new(0, 0, 80, 24)),
    ] {
        let mut by_keys = six(&layout);
        let keys = teach_by_keys(&mut by_keys);
        let mut by_mouse = six(&layout);
        let (mut clicks, mut gestures) = (0, 0);
        while by_mouse.mode() == Mode::Teach {
            if by_mouse.held.is_some() {
                click_on(&mut by_mouse, screen, 0);
                (clicks, gestures) = (clicks + 1, gestures + 1);
                continue;
            }
            let (c, g) = teach_by_clicks(&mut by_mouse, screen);
            (clicks, gestures) = (clicks + c, gestures + g);
        }
        // the same teaching either way
        let steps = |app: &App| -> Vec<Vec<Action>> {
            (0..6)
                .map(|e| {
                    app.session
                        .trace(e)
                        .unwrap()
                        .steps
                        .iter()
                        .map(|s| s.action)
                        .collect()
                })
                .collect()
        };
        assert_eq!(steps(&by_keys), steps(&by_mouse));
        println!(
            "{}: 6 episodes taught by {keys} keys (arrows, Enter, p, d) or {clicks} clicks \
             ({gestures} gestures, a double click one)",
            layout.name
        );
        assert!(clicks < keys, "{clicks} clicks, {keys} keys");
    }
}

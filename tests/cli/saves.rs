//! Saved sessions: exact round trips, resuming equals never stopping, bad files refused
//! with file, line and key, and a failed save leaving the previous one intact.

use crate::common;
use proptest::prelude::*;
use sorter::agent::{AgentKind, Session, SessionConfig};
use sorter::domain::{Layout, StartMode};
use sorter::experiment::{csv_text, run};
use sorter::instruct::TeacherKind;
use sorter::save;

fn config(agent: AgentKind, start: StartMode, seed: u64, teacher: TeacherKind) -> SessionConfig {
    let mut c = SessionConfig::new(Layout::classic(), agent, start, seed);
    c.teacher = teacher;
    c
}

/// Runs episodes as the runner does: learning the models whenever they are due.
fn go_on(s: &mut Session, episodes: u32) {
    for _ in 0..episodes {
        if s.needs_model_learning() {
            s.learn_models(&mut |_, _| {}).unwrap();
        }
        s.run_episode();
    }
}

fn reload(s: &Session) -> Session {
    save::from_toml(&save::to_toml(s), "test.toml").unwrap_or_else(|e| panic!("{e}"))
}

/// A session stopped mid-episode after `episodes` episodes and `steps` more options.
fn stopped(c: SessionConfig, episodes: u32, steps: u32) -> Session {
    let mut s = run(c, episodes, &mut |_, _| {}).unwrap();
    for _ in 0..steps {
        if s.steps_in_episode() + 1 >= s.layout().step_cap {
            break;
        }
        s.step();
    }
    s
}

#[test]
fn resuming_mid_episode_and_going_on_equals_never_stopping() {
    for (agent, start, seed, teacher) in [
        (AgentKind::If, StartMode::Random, 3, TeacherKind::Noisy(0.3)),
        (
            AgentKind::Phi,
            StartMode::Blocks(20),
            5,
            TeacherKind::Oracle,
        ),
        (AgentKind::Q, StartMode::Fixed, 7, TeacherKind::Oracle),
    ] {
        let mut never = stopped(config(agent, start, seed, teacher), 15, 4);
        let mut resumed = reload(&never);
        go_on(&mut never, 40);
        go_on(&mut resumed, 40);
        assert_eq!(
            csv_text(never.history()),
            csv_text(resumed.history()),
            "{agent} {seed}"
        );
        assert_eq!(save::to_toml(&never), save::to_toml(&resumed));
    }
}

#[test]
fn a_pointing_teacher_saved_mid_training_reads_back_and_teaches_on_alike() {
    let mut never = Session::new(config(
        AgentKind::If,
        StartMode::Random,
        9,
        TeacherKind::Pointing(0.3),
    ));
    // into the second training episode: the teacher's stream has been drawn from
    for _ in 0..15 {
        never.step();
    }
    let text = save::to_toml(&never);
    assert!(text.contains("teacher = \"pointing:0.3\""), "{text}");
    let mut resumed = reload(&never);
    assert_eq!(resumed.teacher(), TeacherKind::Pointing(0.3));
    assert_eq!(save::to_toml(&resumed), text);
    go_on(&mut never, 8);
    go_on(&mut resumed, 8);
    assert_eq!(csv_text(never.history()), csv_text(resumed.history()));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]
    #[test]
    fn save_load_save_is_byte_identical(
        seed in 0u64..1_000_000,
        agent in prop::sample::select(vec![AgentKind::Q, AgentKind::Pi, AgentKind::If]),
        episodes in 0u32..12,
        steps in 0u32..8,
        noise in prop::sample::select(vec![0.0, 0.3]),
    ) {
        let teacher = if noise > 0.0 { TeacherKind::Noisy(noise) } else { TeacherKind::Oracle };
        let s = stopped(config(agent, StartMode::Random, seed, teacher), episodes, steps);
        let text = save::to_toml(&s);
        prop_assert_eq!(save::to_toml(&reload(&s)), text);
    }
}

fn saved_text() -> String {
    save::to_toml(&stopped(
        config(AgentKind::If, StartMode::Random, 2, TeacherKind::Noisy(0.3)),
        8,
        3,
    ))
}

/// The error of loading `text` with its first `from` replaced by `to`.
fn error_with(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "the save has no `{from}`");
    let bad = text.replacen(from, to, 1);
    match save::from_toml(&bad, "bad.toml") {
        Ok(_) => panic!("`{to}` was accepted"),
        Err(e) => e.to_string(),
    }
}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

#[test]
fn every_bad_file_is_refused_with_file_line_key_and_what_was_expected() {
    let text = saved_text();
    let e = error_with(&text, "format_version = 1", "format_version = 7");
    assert_eq!(
        e,
        "bad.toml:1: format_version: expected 1 (this sorter's session format), found 7"
    );
    // missing key and wrong type: the toml reader names them
    let e = error_with(&text, "train_episodes = 6\n", "");
    assert!(
        e.starts_with("bad.toml") && e.contains("train_episodes"),
        "{e}"
    );
    let e = error_with(&text, "train_episodes = 6", "train_episodes = \"six\"");
    let at = line_of(&text, "train_episodes = 6");
    assert!(e.starts_with(&format!("bad.toml:{at}: ")), "{e}");
    // a probability out of range, at its own line
    let e = error_with(&text, "frac_pi = ", "frac_pi = 7.5 #");
    let at = line_of(&text, "frac_pi = ");
    assert!(
        e.starts_with(&format!(
            "bad.toml:{at}: history[0].frac_pi: expected a probability"
        )),
        "{e}"
    );
    // a thing the room lacks
    let e = error_with(&text, "robot = \"", "robot = \"B9\" #");
    assert!(
        e.contains("room.robot: expected a thing of the room"),
        "{e}"
    );
    // the history must match the episode count
    // 6 taught and 8 more episodes
    let e = error_with(&text, "\nepisode = 14\n", "\nepisode = 15\n");
    assert!(
        e.contains("history: expected one row per finished episode (15), found 14"),
        "{e}"
    );
    let e = error_with(&text, "\nepisode = 8\n", "\nepisode = 9\n");
    assert!(e.contains("history[8].episode: expected 8"), "{e}");
    // MLN text that does not parse
    let e = error_with(&text, "GotoBasket(a) v", "GotoBasket(a) v v");
    assert!(e.contains("models.pi[") && e.contains(".mln"), "{e}");
    // the wrong number of Q-values
    let e = error_with(&text, "q = [", "q = [1.0, ");
    assert!(e.contains("q.rows[0]: expected 14 values"), "{e}");
}

#[test]
fn a_q_table_over_things_the_layout_lacks_is_refused() {
    let text = saved_text();
    // the classic room has 6 things: option indices 8.. do not exist
    let start = text.find("visits = [").unwrap() + "visits = [".len();
    let end = start + text[start..].find(']').unwrap();
    let mut visits: Vec<String> = text[start..end].split(", ").map(String::from).collect();
    visits[10] = "3".into();
    let bad = format!("{}{}{}", &text[..start], visits.join(", "), &text[end..]);
    let e = save::from_toml(&bad, "bad.toml").err().unwrap().to_string();
    assert!(
        e.contains("has a value for option 10, but the layout has only 8 options"),
        "{e}"
    );
}

#[test]
fn a_failed_save_leaves_the_previous_one_intact() {
    let dir = common::dir("failed-save");
    let path = dir.join("s.toml");
    let first = stopped(
        config(AgentKind::Q, StartMode::Random, 1, TeacherKind::Oracle),
        3,
        0,
    );
    save::save(&path, &first).unwrap();
    let before = std::fs::read(&path).unwrap();
    // the temporary file cannot be created: the write fails before touching the save
    let tmp = dir.join(format!(".s.toml.tmp{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let later = stopped(
        config(AgentKind::Q, StartMode::Random, 1, TeacherKind::Oracle),
        9,
        0,
    );
    assert!(save::save(&path, &later).is_err());
    assert_eq!(std::fs::read(&path).unwrap(), before);
    std::fs::remove_dir(&tmp).unwrap();
    // a torn temporary file left by a killed save does not change what loads
    std::fs::write(&tmp, &before[..before.len() / 2]).unwrap();
    assert_eq!(
        save::to_toml(&save::load(&path).unwrap()).as_bytes(),
        before
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_app_resumed_from_its_save_goes_on_as_the_app_never_stopped() {
    use crate::train::{train_and_run, update_learning};
    use ratatui::crossterm::event::{KeyCode, KeyEvent};
    use sorter::tui::update::{Msg, update};
    use sorter::tui::{App, Options};
    let key = |c| Msg::Key(KeyEvent::from(c));
    let mut o = Options::defaults();
    o.train_episodes = 2;
    o.teacher = TeacherKind::Noisy(0.3);
    let mut app = App::new(o);
    train_and_run(&mut app, 3).unwrap();
    // mid-episode, as a person stepping leaves it
    for _ in 0..3 {
        update(&mut app, key(KeyCode::Char(' ')));
    }
    let text = save::to_toml(&app.session);
    let mut resumed = App::resume(
        save::from_toml(&text, "s.toml").unwrap(),
        false,
        Some("s.toml".into()),
    );
    // Enter finishes an episode (and the next key lets go of its end); a relearning the
    // app asks for is done here and now
    let target = app.session.episode() + 15;
    for a in [&mut app, &mut resumed] {
        for _ in 0..200 {
            if a.session.episode() >= target {
                break;
            }
            update_learning(a, key(KeyCode::Enter));
        }
        update(a, key(KeyCode::Char(' ')));
    }
    assert_eq!(app.session.episode(), target);
    assert_eq!(save::to_toml(&app.session), save::to_toml(&resumed.session));
}

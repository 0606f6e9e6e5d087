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
    let e = error_with(&text, "format_version = 2", "format_version = 7");
    assert_eq!(
        e,
        "bad.toml:1: format_version: expected 1 to 2 (the session formats this sorter reads), found 7"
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
    // a history line that does not read, at its own line
    let row = "\n    \"3 train ";
    let at = line_of(&text, row.trim_start_matches('\n'));
    let e = error_with(&text, row, "\n    \"3 trained ");
    assert!(
        e.starts_with(&format!(
            "bad.toml:{at}: episodes.lines[3]: phase: expected train or test, found `trained`"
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
        e.contains("episodes.lines: expected one row per finished episode (15), found 14"),
        "{e}"
    );
    let e = error_with(&text, "\"8 test ", "\"9 test ");
    assert!(e.contains("episodes.lines[8]: episode: expected 8"), "{e}");
    // MLN text that does not parse
    let e = error_with(&text, "GotoBasket(a) v", "GotoBasket(a) v v");
    assert!(e.contains("models.pi[") && e.contains(".mln"), "{e}");
    // a Q-table line that does not read, at its own line
    let first = text.find("\ntable = [\n").unwrap() + "\ntable = [\n".len();
    let at = text[..first].lines().count() + 1;
    let bad = format!("{}    \"7 0:x:1\",\n{}", &text[..first], &text[first..]);
    let e = save::from_toml(&bad, "bad.toml").err().unwrap().to_string();
    assert_eq!(
        e,
        format!("bad.toml:{at}: q.table[0]: expected a Q-value, found `x`")
    );
}

#[test]
fn a_q_table_over_things_the_layout_lacks_is_refused() {
    let text = saved_text();
    // the classic room has 6 things: option indices 8.. do not exist
    let first = text.find("\ntable = [\n").unwrap() + "\ntable = [\n".len();
    let bad = format!("{}    \"1 10:0.5:3\",\n{}", &text[..first], &text[first..]);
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

/// A save of format 1 (written by the sorter before format 2, `sorter run --seed 3
/// --teacher noisy:0.3 --episodes 1 --save`) loads, describes the same session as one run
/// afresh to the same point, and goes on alike.
#[test]
fn a_version_1_save_still_loads_and_goes_on_as_the_session_it_saved() {
    let text = std::fs::read_to_string("tests/data/session_v1.toml").unwrap();
    assert!(text.starts_with("format_version = 1\n"));
    let mut old = save::from_toml(&text, "session_v1.toml").unwrap_or_else(|e| panic!("{e}"));
    let mut afresh = run(
        config(AgentKind::If, StartMode::Random, 3, TeacherKind::Noisy(0.3)),
        1,
        &mut |_, _| {},
    )
    .unwrap();
    assert!(save::to_toml(&old) == save::to_toml(&afresh));
    assert!(save::to_toml(&old).starts_with("format_version = 2\n"));
    // a format 1 history value that cannot be true is refused at its own line
    let row = text.find("\n[[history]]\n").unwrap();
    let ret = row + text[row..].find("\nret = ").unwrap() + 1;
    let at = text[..ret].lines().count() + 1;
    let bad = format!(
        "{}ret = 1e19 #{}",
        &text[..ret],
        &text[ret + "ret = ".len()..]
    );
    let e = save::from_toml(&bad, "v1.toml").err().unwrap().to_string();
    assert!(
        e.starts_with(&format!("v1.toml:{at}: history[0].ret: expected ")),
        "{e}"
    );
    go_on(&mut old, 5);
    go_on(&mut afresh, 5);
    assert_eq!(csv_text(old.history()), csv_text(afresh.history()));
}

/// The history line of episode `i` in a format 2 save, and its line number.
fn episode_line(text: &str, i: usize) -> (String, usize) {
    let at = text
        .lines()
        .position(|l| l.trim_start().starts_with(&format!("\"{i} ")))
        .unwrap();
    let line = text.lines().nth(at).unwrap();
    (
        line.trim().trim_end_matches(',').trim_matches('"').into(),
        at + 1,
    )
}

/// Replaces field `field` (0-based) of episode `i`'s history line by `to`; the error.
fn row_error(text: &str, i: usize, field: usize, to: &str) -> (String, usize) {
    let (line, at) = episode_line(text, i);
    let mut words: Vec<&str> = line.split(' ').collect();
    words[field] = to;
    let bad = text.replacen(
        &format!("\"{line}\""),
        &format!("\"{}\"", words.join(" ")),
        1,
    );
    match save::from_toml(&bad, "bad.toml") {
        Ok(_) => panic!("`{to}` as field {field} of episode {i} was accepted"),
        Err(e) => (e.to_string(), at),
    }
}

#[test]
fn impossible_history_values_are_refused_at_their_line() {
    // no replays kept of the early episodes: the rows are checked by what they mean alone
    let mut s = stopped(
        config(AgentKind::If, StartMode::Random, 2, TeacherKind::Noisy(0.3)),
        8,
        0,
    );
    s.set_max_memory(16 << 10);
    assert!(s.replays_dropped() > 8, "{}", s.replays_dropped());
    let text = save::to_toml(&s);
    assert!(save::from_toml(&text, "good.toml").is_ok());
    // fields: episode phase steps optimal_steps ret optimal_return wrong_drops duration
    // truncated by_pi by_phi by_q
    // as many options to Q as the episode has steps: with pi's and Phi's, too many
    let (line, _) = episode_line(&text, 7);
    let steps = line.split(' ').nth(2).unwrap().to_string();
    for (i, field, to, said) in [
        (7, 4, "18446744073709551615", "ret: expected what"),
        (7, 5, "-100000000", "optimal_return: expected 14"),
        (
            7,
            3,
            "1000",
            "optimal_steps: expected 11 or 12 (the planner's for 3 objects)",
        ),
        (7, 3, "10", "optimal_steps: expected 11 or 12"),
        (
            7,
            6,
            "4",
            "wrong_drops: expected at most 3 (one per object)",
        ),
        (7, 2, "5", "steps: expected at least the optimal"),
        (7, 2, "201", "steps: expected at most the cap"),
        (7, 7, "1", "duration: expected at least"),
        (7, 9, "99", "by_pi: expected at most the"),
        (
            7,
            11,
            steps.as_str(),
            "by_q: expected the models' options to be at most",
        ),
        (
            8,
            1,
            "train",
            "phase: expected test: the training ended at episode 6",
        ),
        (7, 4, "NaN", "return: expected a finite number"),
    ] {
        let (e, at) = row_error(&text, i, field, to);
        assert!(
            e.starts_with(&format!("bad.toml:{at}: episodes.lines[{i}]: ")) && e.contains(said),
            "{to} as field {field}: {e}"
        );
    }
    // a row whose replay is kept agrees with it
    let kept = s.traces().back().unwrap().episode as usize;
    let (line, _) = episode_line(&text, kept);
    let longer = line.split(' ').nth(7).unwrap().parse::<f64>().unwrap() + 1.0;
    let (e, at) = row_error(&text, kept, 7, &longer.to_string());
    assert!(
        e.starts_with(&format!(
            "bad.toml:{at}: episodes.lines[{kept}]: duration: expected "
        )) && e.ends_with(&format!(
            "(the episode's replay, kept in the file), found {longer}"
        )),
        "{e}"
    );
}

/// A long session (scaled down: a lowered memory bound and a lowered write limit, the same
/// code): its save stays within the bound's share and loads; a text over the limit is
/// refused at write time, and nothing is written.
#[test]
fn a_long_sessions_save_loads_and_one_over_the_limit_is_never_written() {
    let mut c = config(AgentKind::Q, StartMode::Random, 4, TeacherKind::Oracle);
    c.max_memory = 128 << 10;
    let s = run(c, 400, &mut |_, _| {}).unwrap();
    assert!(s.bounded_bytes() <= 128 << 10);
    assert!(s.replays_dropped() > 0);
    let dir = common::dir("long-save");
    let path = dir.join("long.toml");
    let text = save::to_toml(&s);
    // the save streamed into its file, within a limit it just fits
    save::save_within(&path, &s, text.len() as u64).unwrap();
    assert_eq!(std::fs::read_to_string(&path).unwrap(), text);
    let loaded = save::load(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(csv_text(loaded.history()), csv_text(s.history()));
    // the quick look of `--load` and the app's list finds its episode near the top
    let seen = save::autosaves::summary(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(seen.episode, s.episode());
    let other = dir.join("over.toml");
    for e in [
        save::save_within(&other, &s, text.len() as u64 - 1).unwrap_err(),
        save::write_within(&other, &text, text.len() as u64 - 1).unwrap_err(),
    ] {
        assert!(
            e.to_string().contains("over the") && e.to_string().contains("nothing was written"),
            "{e}"
        );
        assert!(!other.exists());
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            1,
            "a temporary file was left"
        );
    }
}

/// A bad MLN among the earlier models is reported at its own key and line, not at the
/// current models'.
#[test]
fn a_bad_earlier_model_is_refused_at_its_own_key_and_line() {
    let s = stopped(
        config(AgentKind::If, StartMode::Random, 2, TeacherKind::Noisy(0.3)),
        30,
        0,
    );
    let text = save::to_toml(&s);
    let earlier = text
        .find("\n[[earlier_models]]\n")
        .expect("models were relearned");
    let phi = earlier + text[earlier..].find("\n[earlier_models.phi]\n").unwrap();
    let mln = phi + text[phi..].find("\nmln = \"\"\"\n").unwrap() + "\nmln = \"\"\"\n".len();
    let at = text[..mln].lines().count();
    let bad = format!("{}((\n{}", &text[..mln], &text[mln..]);
    let e = save::from_toml(&bad, "bad.toml").err().unwrap().to_string();
    assert!(
        e.starts_with(&format!("bad.toml:{at}: earlier_models[0].phi.mln: ")),
        "{e}"
    );
}

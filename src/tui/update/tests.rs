//! The update's tests: teaching by keys, episode ends, learning, fast-forward, saving,
//! quitting and loading, each checked against what the user sees or what is written.

use super::*;
use crate::domain::Action;
use crate::instruct::{TeacherKind, oracle_action};
use crate::tui::app::Options;
use crate::tui::train::{train_and_run, update_learning};
use ratatui::crossterm::event::{KeyCode, KeyModifiers};

fn key(c: KeyCode) -> Msg {
    Msg::Key(KeyEvent::from(c))
}

fn human(train: u32) -> App {
    let mut o = Options::defaults();
    o.train_episodes = train;
    App::new(o)
}

/// An app whose oracle teaches `train` episodes.
fn oracle(train: u32) -> App {
    let mut o = Options::defaults();
    o.train_episodes = train;
    o.teacher = TeacherKind::Oracle;
    App::new(o)
}

#[test]
fn tui_a_human_teaches_by_pointing_and_speaking() {
    let mut app = human(1);
    assert_eq!(app.mode(), Mode::Teach);
    assert_eq!(app.tick_interval(), None, "an idle app waits for keys only");
    update(&mut app, key(KeyCode::Right));
    assert_eq!(app.pointer, 1);
    update(&mut app, key(KeyCode::Left));
    assert_eq!(app.pointer, 0);
    // teach the whole episode: pointer onto the oracle's target, then Enter, or speak
    let mut said = 0;
    while app.mode() == Mode::Teach {
        let state = *app.session.state();
        let steps = app.session.steps_in_episode();
        match oracle_action(&state, app.session.layout()) {
            Action::Goto(t) => {
                app.pointer = state.position(t);
                update(&mut app, key(KeyCode::Enter));
            }
            Action::Pickup => {
                said += 1;
                update(&mut app, key(KeyCode::Char('p')));
            }
            Action::Drop => {
                said += 1;
                update(&mut app, key(KeyCode::Char('d')));
            }
        }
        if app.mode() == Mode::Teach {
            assert_eq!(app.session.steps_in_episode(), steps + 1, "{}", app.message);
        }
    }
    assert_eq!(said, 6);
    let (pi, phi) = app.session.dataset_sizes();
    let row = &app.session.history()[0];
    assert_eq!(
        row.steps, row.optimal_steps,
        "the oracle's gestures are optimal"
    );
    // every gesture is in D_pi; spoken words have no Phi reading
    assert_eq!((pi, phi), (row.steps as usize, row.steps as usize - said));
    assert_eq!(app.mode(), Mode::Learn);
    assert!(app.learning.is_some());
}

/// Points at `t` with the pointer and Enter.
fn point(app: &mut App, t: crate::domain::Thing) {
    app.pointer = app.session.state().position(t);
    update(app, key(KeyCode::Enter));
}

#[test]
fn tui_an_episode_end_is_held_until_a_key_that_acts_on_the_room() {
    let mut app = human(2);
    while app.held.is_none() {
        let state = *app.session.state();
        let gesture =
            crate::instruct::point_at(&state, oracle_action(&state, app.session.layout()));
        let crate::instruct::Instruction::Point(t) = gesture else {
            unreachable!("the oracle points")
        };
        point(&mut app, t);
    }
    let held = app.held.clone().unwrap();
    assert!(held.state.is_done(), "the final room, every object sorted");
    assert_eq!(app.room(), &held.state);
    assert_ne!(app.room(), app.session.state());
    assert!(
        app.message.starts_with("episode 1 (train) over: return "),
        "{}",
        app.message
    );
    assert!(!app.alerting(), "a clean episode is no bad news");
    // ? opens the help and keeps the end; the next key that acts on the room only
    // lets go of it
    update(&mut app, key(KeyCode::Char('?')));
    assert!(app.held.is_some());
    update(&mut app, key(KeyCode::Enter));
    assert_eq!(app.held, None);
    assert_eq!(app.session.steps_in_episode(), 0, "Enter did nothing else");
    assert_eq!(app.message, "episode 2 starts");
    assert_eq!(app.room(), app.session.state());
}

#[test]
fn tui_truncation_and_wrong_drops_are_flagged_in_words() {
    let mut o = Options::defaults();
    o.layout.step_cap = 6;
    o.train_episodes = 2;
    let mut app = App::new(o);
    for _ in 0..6 {
        update(&mut app, key(KeyCode::Char('a')));
    }
    assert!(
        app.message
            .contains("over: TRUNCATED at 6 steps, room unsorted, return "),
        "{}",
        app.message
    );
    assert!(app.alerting());
    assert!(app.held.as_ref().is_some_and(|h| h.row.truncated));
    // a wrong drop: O1 into a basket of another colour
    update(&mut app, key(KeyCode::Char('a')));
    let state = *app.session.state();
    let o1 = state.objects().next().unwrap();
    let wrong = state
        .baskets()
        .find(|&b| state.colour(b) != state.colour(o1))
        .unwrap();
    for t in [o1, o1, wrong, wrong] {
        if app.session.state().robot_at() == t || app.session.state().carrying() == Some(t) {
            let word = if app.session.state().carrying().is_some() {
                'd'
            } else {
                'p'
            };
            update(&mut app, key(KeyCode::Char(word)));
        } else {
            point(&mut app, t);
        }
    }
    let last = app.last.clone().unwrap();
    assert!(last.action == "Drop" && last.wrong_drop, "{last:?}");
    // a key that means nothing replaces the message, any other clears it
    update(&mut app, key(KeyCode::Char('x')));
    assert_eq!(app.message, "x does nothing here (? lists the keys)");
    update(&mut app, key(KeyCode::Right));
    assert_eq!(app.message, "");
}

#[test]
fn tui_counts_are_singular_for_one() {
    use crate::tui::app::{count, per_second};
    assert_eq!(count(1, "wrong drop"), "1 wrong drop");
    assert_eq!(count(0, "wrong drop"), "0 wrong drops");
    assert_eq!(per_second(1), "1 step/s");
    assert_eq!(per_second(4), "4 steps/s");
    let mut app = human(1);
    app.speed = 0;
    update(&mut app, key(KeyCode::Char('o')));
    update(&mut app, key(KeyCode::Char('-')));
    assert_eq!(app.message, "speed 1 step/s");
}

#[test]
fn tui_a_refused_gesture_changes_nothing_and_says_why() {
    let mut app = human(1);
    let before = *app.session.state();
    // Drop with empty hands is not possible
    update(&mut app, key(KeyCode::Char('d')));
    assert_eq!(*app.session.state(), before);
    assert_eq!(app.session.dataset_sizes(), (0, 0));
    assert!(!app.message.is_empty());
}

#[test]
fn tui_training_learning_and_fast_forward() {
    let mut app = oracle(2);
    assert!(
        app.running && app.tick_interval().is_some(),
        "the oracle plays on ticks"
    );
    train_and_run(&mut app, 1).unwrap();
    assert_eq!(app.mode(), Mode::Watch);
    assert!(app.decision.is_some());
    assert_eq!(app.decision.as_ref().unwrap().models.len(), 3);
    assert_eq!(app.session.history().len(), 3);
    assert_eq!(app.tick_interval(), None);
    update(&mut app, key(KeyCode::Char('f')));
    let mut ticks = 0;
    while app.fast_forward.is_some() {
        update(&mut app, Msg::Tick);
        ticks += 1;
        assert!(ticks < 10_000);
    }
    assert_eq!(app.session.history().len(), 103);
    // t hands control back to the teacher; the models are learned again after
    update(&mut app, key(KeyCode::Char('t')));
    assert_eq!(app.mode(), Mode::Teach);
    let mut learn = false;
    for _ in 0..500 {
        let effects = update(&mut app, key(KeyCode::Char(' ')));
        learn = effects.iter().any(|e| matches!(e, Effect::Learn(..)));
        if learn {
            break;
        }
    }
    assert!(learn);
    assert_eq!(app.mode(), Mode::Learn);
}

#[test]
fn tui_a_relearning_between_episodes_does_not_stop_a_fast_forward() {
    let mut o = Options::defaults();
    o.train_episodes = 2;
    o.teacher = TeacherKind::Noisy(0.5);
    let mut app = App::new(o);
    train_and_run(&mut app, 0).unwrap();
    let first = app.session.learnings();
    update(&mut app, key(KeyCode::Char('f')));
    let mut relearned = 0;
    let mut ticks = 0;
    while app.fast_forward.is_some() {
        ticks += 1;
        assert!(ticks < 10_000);
        let job = update(&mut app, Msg::Tick)
            .into_iter()
            .find_map(|e| match e {
                Effect::Learn(job) => Some(job),
                _ => None,
            });
        if let Some(job) = job {
            assert!(app.learning.as_ref().is_some_and(|l| l.relearning));
            assert!(
                app.fast_forward.is_some(),
                "the relearning paused it, no more"
            );
            let result = job.run(&mut |_, _| {});
            update(&mut app, Msg::Learned(Box::new(result)));
            assert_eq!(app.mode(), Mode::Watch);
            relearned += 1;
        }
    }
    assert!(
        relearned > 0,
        "a noisy teacher's robot earns examples to relearn from"
    );
    assert_eq!(app.session.learnings(), first + relearned);
    assert_eq!(app.session.history().len(), 102);
}

#[test]
fn tui_enter_finishes_the_episode_under_the_largest_step_cap() {
    // `step_cap + 1` wrapped to 0 here, and Enter did nothing
    let mut o = Options::defaults();
    o.layout.step_cap = u32::MAX;
    o.train_episodes = 1;
    o.teacher = TeacherKind::Oracle;
    let mut app = App::new(o);
    train_and_run(&mut app, 0).unwrap();
    let episode = app.session.episode();
    update(&mut app, key(KeyCode::Enter));
    assert_eq!(app.session.episode(), episode + 1, "{}", app.message);
}

#[test]
fn tui_speed_and_overlays() {
    let mut app = human(1);
    let s = app.steps_per_second();
    update(&mut app, key(KeyCode::Char('?')));
    assert_eq!(app.overlay, Some(Overlay::Help));
    update(&mut app, key(KeyCode::Esc));
    assert_eq!(app.overlay, None);
    assert!(!app.quit);
    update(&mut app, key(KeyCode::Char('m')));
    assert_eq!(
        app.overlay, None,
        "no formulas before the models are learned"
    );
    update(&mut app, key(KeyCode::Char('o')));
    update(&mut app, key(KeyCode::Char('+')));
    assert!(app.steps_per_second() > s);
    update(&mut app, key(KeyCode::Esc));
    assert!(app.quit);
}

/// The session file a list of effects writes, if it writes one to `path`.
fn written(effects: &[Effect], path: &str) -> Option<String> {
    effects.iter().find_map(|e| match e {
        Effect::Save { path: p, text, .. } if p == std::path::Path::new(path) => Some(text.clone()),
        _ => None,
    })
}

#[test]
fn tui_quitting_unsaved_work_asks_first_and_the_autosave_is_written_either_way() {
    let mut app = human(1);
    // nothing done: q quits at once and leaves the last autosave alone
    let effects = update(&mut app, key(KeyCode::Char('q')));
    assert!(app.quit && effects.is_empty());
    let mut app = human(1);
    update(&mut app, key(KeyCode::Char('a')));
    for quit in [KeyCode::Char('q'), KeyCode::Esc] {
        update(&mut app, key(quit));
        assert_eq!(app.overlay, Some(Overlay::ConfirmQuit));
        assert!(!app.quit);
        update(&mut app, key(KeyCode::Esc));
        assert_eq!(app.overlay, None, "Esc goes back");
    }
    update(&mut app, key(KeyCode::Char('q')));
    let effects = update(&mut app, key(KeyCode::Char('y')));
    assert!(app.quit);
    let text = written(&effects, crate::save::AUTOSAVE).expect("autosaved on quit");
    let resumed = crate::save::from_toml(&text, "autosave").unwrap();
    assert_eq!(resumed.steps_in_episode(), 1);
    // Ctrl-C asks nothing, even from the question, and autosaves too
    let ctrl_c = Msg::Key(KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL));
    let mut app = human(1);
    update(&mut app, key(KeyCode::Char('a')));
    update(&mut app, key(KeyCode::Char('q')));
    let effects = update(&mut app, ctrl_c);
    assert!(app.quit);
    assert!(written(&effects, crate::save::AUTOSAVE).is_some());
}

#[test]
fn tui_s_saves_under_a_name_and_then_q_quits_at_once() {
    let mut app = human(1);
    update(&mut app, key(KeyCode::Char('a')));
    update(&mut app, key(KeyCode::Char('s')));
    assert_eq!(
        app.overlay,
        Some(Overlay::SaveAs {
            name: "session".into(),
            then_quit: false
        })
    );
    for _ in 0.."session".len() {
        update(&mut app, key(KeyCode::Backspace));
    }
    // keys that mean something elsewhere are letters of the name here
    for c in "q/x".chars() {
        update(&mut app, key(KeyCode::Char(c)));
    }
    assert!(!app.quit);
    assert!(update(&mut app, key(KeyCode::Enter)).is_empty());
    assert!(app.message.contains("found `q/x`"), "{}", app.message);
    update(&mut app, key(KeyCode::Backspace));
    update(&mut app, key(KeyCode::Backspace));
    update(&mut app, key(KeyCode::Char('1')));
    let effects = update(&mut app, key(KeyCode::Enter));
    let text = written(&effects, "saves/q1.toml").expect("saved under the name");
    assert_eq!(text, crate::save::to_toml(&app.session));
    let path = std::path::PathBuf::from("saves/q1.toml");
    update(
        &mut app,
        Msg::Saved {
            save: SaveKind::User { then_quit: false },
            path: path.clone(),
            result: Ok(()),
        },
    );
    assert_eq!(app.message, "saved to saves/q1.toml");
    assert_eq!(app.save_path, Some(path));
    update(&mut app, key(KeyCode::Char('q')));
    assert!(app.quit, "saved work: no question");
}

#[test]
fn tui_saving_from_the_quit_question_quits_once_written() {
    let mut app = human(1);
    update(&mut app, key(KeyCode::Char('a')));
    update(&mut app, key(KeyCode::Char('q')));
    update(&mut app, key(KeyCode::Char('s')));
    let effects = update(&mut app, key(KeyCode::Enter));
    assert!(written(&effects, "saves/session.toml").is_some());
    assert!(!app.quit, "not before the file is written");
    let saved = |result| Msg::Saved {
        save: SaveKind::User { then_quit: true },
        path: "saves/session.toml".into(),
        result,
    };
    update(
        &mut app,
        saved(Err(crate::files::FileError::Io(std::io::Error::other(
            "disk full",
        )))),
    );
    assert!(!app.quit);
    assert_eq!(app.message, "saves/session.toml: cannot save: disk full");
    update(&mut app, saved(Ok(())));
    assert!(app.quit);
}

#[test]
fn tui_autosaves_at_every_episode_end_and_after_a_fast_forward() {
    let mut app = oracle(1);
    let mut autosaves = Vec::new();
    for _ in 0..200 {
        if app.mode() == Mode::Watch {
            break;
        }
        let effects = update_learning(&mut app, Msg::Tick);
        autosaves.extend(written(&effects, crate::save::AUTOSAVE));
    }
    // the taught episode's end: resumed, it starts the next episode
    assert_eq!(autosaves.len(), 1);
    let resumed = crate::save::from_toml(&autosaves[0], "autosave").unwrap();
    assert_eq!((resumed.episode(), resumed.steps_in_episode()), (1, 0));
    update(&mut app, key(KeyCode::Char('f')));
    let mut during = 0;
    let mut last = None;
    let mut ticks = 0;
    while app.fast_forward.is_some() {
        ticks += 1;
        assert!(ticks < 10_000);
        let effects = update_learning(&mut app, Msg::Tick);
        if app.fast_forward.is_some() {
            during += written(&effects, crate::save::AUTOSAVE).iter().count();
        } else {
            last = written(&effects, crate::save::AUTOSAVE);
        }
    }
    assert_eq!(during, 0, "a fast-forward autosaves at its end only");
    let resumed = crate::save::from_toml(&last.expect("autosaved at the end"), "a").unwrap();
    assert_eq!(resumed.episode(), app.session.episode());
}

#[test]
fn tui_a_save_picked_from_the_list_replaces_the_session() {
    let mut trained = oracle(1);
    train_and_run(&mut trained, 3).unwrap();
    let saved = crate::save::to_toml(&trained.session);
    let mut app = human(1);
    let saves = ["saves/a.toml", "saves/b.toml"]
        .map(|p| crate::save::autosaves::Summary {
            path: p.into(),
            episode: 0,
            modified: None,
        })
        .to_vec();
    app.overlay = Some(Overlay::Pick {
        saves,
        selected: 0,
        at: std::time::SystemTime::UNIX_EPOCH,
    });
    update(&mut app, key(KeyCode::Down));
    update(&mut app, key(KeyCode::Down));
    let effects = update(&mut app, key(KeyCode::Enter));
    assert!(matches!(&effects[..], [Effect::Load(p)] if p == std::path::Path::new("saves/b.toml")));
    let session = crate::save::from_toml(&saved, "saves/b.toml").unwrap();
    update(
        &mut app,
        Msg::Loaded("saves/b.toml".into(), Box::new(Ok(session))),
    );
    assert_eq!(crate::save::to_toml(&app.session), saved);
    assert_eq!(app.mode(), Mode::Watch);
    assert!(
        app.message.starts_with("resumed saves/b.toml at episode 5"),
        "{}",
        app.message
    );
    // a file that does not load says why and changes nothing
    let before = crate::save::to_toml(&app.session);
    update(
        &mut app,
        Msg::Loaded(
            "x.toml".into(),
            Box::new(Err(crate::save::SaveError {
                file: "x.toml".into(),
                line: Some(3),
                message: "bad".into(),
            })),
        ),
    );
    assert_eq!(app.message, "x.toml:3: bad");
    assert_eq!(crate::save::to_toml(&app.session), before);
}

#[test]
fn tui_an_automatic_teacher_is_asked_the_review_as_headless() {
    // the app learns on a worker, the runner in place: both review the teaching alike
    let mut reviewed = 0;
    for seed in 1..=4 {
        let mut o = Options::defaults();
        o.teacher = TeacherKind::Oracle;
        o.seed = seed;
        let mut app = App::new(o);
        train_and_run(&mut app, 0).unwrap();
        let config = app.session.config().clone();
        let headless = crate::experiment::run(config, 0, &mut |_, _| {}).unwrap();
        assert_eq!(
            app.session.questions_reviewed(),
            headless.questions_reviewed(),
            "seed {seed}"
        );
        assert_eq!(app.session.learnings(), headless.learnings(), "seed {seed}");
        reviewed += app.session.questions_reviewed();
    }
    assert!(reviewed > 0, "some seed's teaching was reviewed");
}

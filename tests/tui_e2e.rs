//! End to end: the real binary in tmux at 100x30. A person's first session: teach a whole
//! training episode with the arrows, Enter, p and d (the screen checked after each step),
//! let the oracle teach the rest, step once after training, see the three confidence bars
//! and the plots, resize to 60x20 and back, quit with q; the process exits 0 and the
//! normal screen is back. And the autosave: the app killed with SIGKILL mid-episode
//! leaves an autosave that resumes at that episode's start. And plain terminals: the large
//! room at 80x24 and 60x18 under TERM=xterm-16color (no 256-colour nor 24-bit codes in the
//! pane) and under LC_ALL=C (only ASCII), every thing and the carried object whole, and
//! the terminal restored on quit. And the mouse: a training episode taught by clicks (the
//! SGR bytes a terminal sends), then SIGTERM, after which the terminal is restored with
//! its mouse reports off. And the robot's question (`--ask-budget 1`): it stops the robot
//! on screen, and Esc lets the robot decide.
// Test code: an unwrap that fails is a failed test, with its message.
#![allow(clippy::unwrap_used)]

#[path = "common/bin.rs"]
mod common;
use common::dir as scratch;
use std::path::PathBuf;
use std::process::Command;

#[path = "common/screen.rs"]
mod screen;
#[path = "common/tmux.rs"]
mod tmux;
use tmux::Tmux;

/// Whether tmux can run here. Without it the end-to-end tests say so and pass, so that the
/// README's test command works on a machine without tmux; under CI (CI=true, where
/// `.ci/run` installs it) a missing tmux is a failure.
fn tmux_available() -> bool {
    tmux::available("tmux", "-V", "tui_e2e")
}

/// The step count on the status line: `step 3, optimal 12` from 120 columns,
/// `3/12 steps` below.
fn step(screen: &str) -> Option<u32> {
    let line = status(screen);
    let digits = match line.find(" | step ") {
        Some(i) => &line[i + 8..],
        None => {
            let before = &line[..line.find(" steps | ")?];
            &before[before.rfind(" | ")? + 3..]
        }
    };
    digits
        .chars()
        .take_while(char::is_ascii_digit)
        .collect::<String>()
        .parse()
        .ok()
}

/// The status line (`episode 1 (train) | return ... | step ...`, or compact).
fn status(screen: &str) -> &str {
    screen
        .lines()
        .find(|l| l.contains(" | step ") || l.contains(" steps | "))
        .unwrap_or("")
}

/// Presses a key and waits until the step count moves past `before`.
fn act(t: &Tmux, key: &str, before: u32, what: &str) -> String {
    t.keys(&[key]);
    t.wait_for(what, |s| step(s).is_some_and(|n| n != before))
}

/// `sorter tui ARGS` in a fresh folder `name` (the app autosaves to saves/ beside it), in
/// tmux at 100x30; `exec`: the pane's process is the app itself, else the shell that runs
/// it prints `EXIT=` and its status after it. None without tmux.
fn app_in_tmux(name: &str, args: &str, exec: bool) -> Option<(Tmux, PathBuf)> {
    let bin = env!("CARGO_BIN_EXE_sorter");
    let dir = scratch(name);
    let cmd = if exec {
        format!(
            "sh -c 'cd \"{}\" && exec \"{bin}\" tui {args}'",
            dir.display()
        )
    } else {
        format!(
            "sh -c 'cd \"{}\" && \"{bin}\" tui {args}; echo EXIT=$?; sleep 60'",
            dir.display()
        )
    };
    if !tmux_available() {
        return None;
    }
    Some((Tmux::start(&cmd, 100, 30), dir))
}

/// The rest of the training, fast (`+` 7 times), taught by the oracle after `o` when
/// `oracle` (else by the session's own automatic teacher); then the models are learned
/// and the screen after training shows.
fn train_fast(t: &Tmux, oracle: bool) {
    if oracle {
        t.keys(&["o"]);
    }
    for _ in 0..7 {
        t.keys(&["+"]);
    }
    t.wait_for("the screen after training", |s| {
        s.contains("after training")
    });
}

/// Quits: the app asks first (the work is not saved), y quits; the screen once the shell
/// has printed the exit status.
fn quit(t: &Tmux) -> String {
    t.keys(&["q"]);
    t.wait_for("the quit question", |s| s.contains("not saved"));
    t.keys(&["y"]);
    t.wait_for("the exit status", |s| s.contains("EXIT="))
}

/// The one autosave in `dir`'s `saves/autosave/`.
fn only_autosave(dir: &std::path::Path) -> PathBuf {
    let files = autosaves(dir);
    assert_eq!(files.len(), 1, "one autosave: {files:?}");
    files.into_iter().next().unwrap()
}

/// The autosaves in `dir`'s `saves/autosave/`, by name (by the time their session started).
fn autosaves(dir: &std::path::Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir.join("saves/autosave"))
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.sort();
    files
}

/// `sorter tui ARGS` again in the folder `dir` of an earlier session (as `app_in_tmux`
/// without `exec`).
fn app_again_in(dir: &std::path::Path, args: &str) -> Tmux {
    let bin = env!("CARGO_BIN_EXE_sorter");
    let cmd = format!(
        "sh -c 'cd \"{}\" && \"{bin}\" tui {args}; echo EXIT=$?; sleep 60'",
        dir.display()
    );
    Tmux::start(&cmd, 100, 30)
}

fn resize(t: &Tmux, w: u16, h: u16) {
    let (w, h) = (w.to_string(), h.to_string());
    t.tmux(&["resize-window", "-t", t.name(), "-x", &w, "-y", &h]);
}

#[test]
fn tui_e2e_teach_watch_resize_quit() {
    let Some((t, dir)) = app_in_tmux("teach", "--seed 3 --train-episodes 3", false) else {
        return;
    };
    // the whole frame: the panel's first line is drawn before the room's last rows
    let s = t.wait_for("the teaching screen", |s| {
        s.contains("Training episode 1 of 3") && shows_token(s, "B3")
    });
    assert!(s.contains(">P1<"), "the pointer starts on P1:\n{s}");
    assert!(
        shows_token(&s, "O1") && shows_token(&s, "B1"),
        "objects and baskets drawn:\n{s}"
    );
    teach_the_first_episode(&t);
    train_fast(&t, true);
    one_decision_after_training(&t);

    // Smaller and back.
    resize(&t, 60, 20);
    let s = t.wait_for("the 60x20 screen", |s| {
        s.contains("Tab:") && s.lines().all(|l| l.chars().count() <= 60)
    });
    assert!(s.contains("Confidence"), "{s}");
    resize(&t, 100, 30);
    t.wait_for("the 100x30 screen again", |s| {
        s.contains("Steps over the optimum") && s.contains("Confidence at this state")
    });

    // Quit: exit status 0, the normal screen is back, and the session is autosaved in a
    // file of its own, which the farewell line names with the command that resumes it.
    let s = quit(&t);
    assert!(s.contains("EXIT=0"), "{s}");
    let autosave = only_autosave(&dir);
    let shown = autosave.strip_prefix(&dir).unwrap().display().to_string();
    let s = t.tmux(&["capture-pane", "-p", "-J", "-t", t.name()]);
    assert!(
        s.contains(&format!(
            "sorter: the session is saved in {shown}; resume it with: sorter tui --load {shown}"
        )),
        "{s}"
    );
    assert!(
        !s.contains("Confidence at this state"),
        "still on the alternate screen:\n{s}"
    );
}

/// Teaches episode 1: each object to the basket below it, with the arrows, Enter, p, d.
/// The pointer is on P1; positions P1-P3 hold O1-O3, P4-P6 hold B1-B3.
fn teach_the_first_episode(t: &Tmux) {
    let mut steps = 0;
    for i in 0..3u32 {
        if i > 0 {
            t.keys(&["Up"]);
            t.keys(&["Right"]);
        }
        let p = format!(">P{}<", i + 1);
        t.wait_for(&p, |s| s.contains(&p));
        let s = act(t, "Enter", steps, "Enter to point at the object");
        steps = step(&s).unwrap();
        let line = status(&s).to_string();
        if line.contains(&format!("Goto(O{})", i + 1)) {
            // the robot went there; now say Pickup
            let s = act(t, "p", steps, "p to say Pickup");
            steps = step(&s).unwrap();
            assert!(status(&s).contains("Pickup by teacher"), "{s}");
        } else {
            // the robot stood at the object: pointing there reads Pickup
            assert!(line.contains("Pickup by teacher"), "{s}");
        }
        let s = t.wait_for("the robot carrying", |s| {
            carried(s).is_some_and(|t| t.starts_with(&format!("O{}", i + 1)))
        });
        assert!(s.contains("D_pi"), "{s}");
        t.keys(&["Down"]);
        let p = format!(">P{}<", i + 4);
        t.wait_for(&p, |s| s.contains(&p));
        let s = act(t, "Enter", steps, "Enter to point at the basket");
        steps = step(&s).unwrap();
        assert!(
            status(&s).contains(&format!("Goto(B{}) by teacher", i + 1)),
            "{s}"
        );
        let s = act(t, "d", steps, "d to say Drop");
        steps = step(&s).unwrap();
        if i < 2 {
            assert!(status(&s).contains("Drop by teacher"), "{s}");
            assert!(
                shows_token(&s, &format!("O{}", i + 1)),
                "the object shows in its basket:\n{s}"
            );
        } else {
            // the episode is over, and the status line tells the same episode as the
            // panel until a key lets go of it
            assert!(status(&s).starts_with(" ep 1 train | "), "{s}");
            assert!(steps > 0, "the episode is over at its last step:\n{s}");
            assert!(s.contains("episode 1 (train) over"), "{s}");
            // the final room is held until a key: every object in its basket
            assert!(s.contains("Training episode 1 of 3: over"), "{s}");
            assert!(s.contains("A key starts episode 2."), "{s}");
            assert!(s.contains("episode over: a key goes on"), "{s}");
        }
    }
}

/// After training, one step: a model decides, the three confidence bars and the plots
/// show.
fn one_decision_after_training(t: &Tmux) {
    let s = t.wait_for("the confidence bars", |s| {
        s.contains("Confidence at this state")
    });
    assert!(s.contains("after training"), "{s}");
    let before = step(&s).unwrap();
    let s = act(t, "Space", before, "space to take one decision");
    assert!(
        ["by pi", "by Phi", "by Q"]
            .iter()
            .any(|w| status(&s).contains(w)),
        "a model decided:\n{s}"
    );
    let bars = s
        .lines()
        .find(|l| l.contains("*pi*") || l.contains("*Phi*") || l.contains("*Q*"))
        .unwrap_or_else(|| panic!("the bars' labels:\n{s}"));
    for name in ["pi", "Phi", "Q"] {
        assert!(bars.contains(name), "bar {name} missing:\n{s}");
    }
    assert!(s.contains("chosen"), "{s}");
    assert!(
        s.contains("Steps over the optimum") && s.contains("optimal"),
        "{s}"
    );
    assert!(s.contains("Decisions per model"), "{s}");
}

#[test]
fn tui_e2e_the_autosave_survives_sigkill_mid_episode() {
    let Some((t, dir)) = app_in_tmux("kill", "--seed 5 --train-episodes 2 --teacher oracle", true)
    else {
        return;
    };
    // training episode 2 under way, past its first step: episode 1's end was autosaved
    t.wait_for("the second training episode, mid-way", |s| {
        s.contains("Training episode 2") && step(s).is_some_and(|n| n > 0)
    });
    t.keys(&["r"]); // pause, so that the episode stays unfinished
    let pid = t.tmux(&["display-message", "-p", "-t", t.name(), "#{pane_pid}"]);
    let killed = Command::new("kill")
        .args(["-KILL", pid.trim()])
        .status()
        .unwrap();
    assert!(killed.success());
    let save = only_autosave(&dir);
    let session = sorter::save::load(&save).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(session.episode(), 1, "episode 1 was the last to end");
    assert_eq!(
        session.steps_in_episode(),
        0,
        "it resumes at the episode's start"
    );
    // and the binary goes on from it
    let out = Command::new(env!("CARGO_BIN_EXE_sorter"))
        .args(["run", "--episodes", "2", "--load"])
        .arg(&save)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The things of the large room.
const LARGE_ROOM_THINGS: [&str; 8] = ["O1", "O2", "O3", "O4", "B1", "B2", "B3", "B4"];

/// The thing's token at `at` in `text`, whole: its name (`O1`), a colour tag (`r`, or
/// `:20` for a colour without a letter), then the end of the word.
fn token_at(text: &str, at: usize) -> Option<&str> {
    let rest = text.get(at..)?;
    let end = rest
        .find(|c: char| !c.is_ascii_alphanumeric() && c != ':')
        .unwrap_or(rest.len());
    let token = &rest[..end];
    let name_ok =
        token.starts_with(['O', 'B']) && token[1..].starts_with(|c: char| c.is_ascii_digit());
    let tag = token.get(2..)?;
    let tag_ok = tag.chars().all(|c| c.is_ascii_lowercase())
        || tag
            .strip_prefix(':')
            .is_some_and(|n| !n.is_empty() && n.chars().all(|c| c.is_ascii_digit()));
    (name_ok && !tag.is_empty() && tag_ok).then_some(token)
}

/// Whether the thing `name` (`O1`) is drawn as a whole token (`O1r`), not only named
/// (`Goto(O1)`, `O1 .14` in the bars).
fn shows_token(screen: &str, name: &str) -> bool {
    screen.match_indices(name).any(|(at, _)| {
        let starts_word = !screen[..at].ends_with(|c: char| c.is_ascii_alphanumeric());
        starts_word && token_at(screen, at).is_some()
    })
}

/// What the robot carries, whole: `@ has O2r` gives `O2r`.
fn carried(screen: &str) -> Option<&str> {
    let at = screen.find("@ has ")? + "@ has ".len();
    token_at(screen, at).filter(|t| t.starts_with('O'))
}

/// The pane with its colours once two captures 0.1 s apart agree: its text can be whole
/// while the redraw after a resize is still arriving.
fn settled_pane(t: &Tmux) -> String {
    let capture = || t.tmux(&["capture-pane", "-p", "-e", "-t", t.name()]);
    let mut pane = capture();
    for _ in 0..30 {
        std::thread::sleep(std::time::Duration::from_millis(100));
        let next = capture();
        if next == pane {
            break;
        }
        pane = next;
    }
    pane
}

/// The large room on a plain terminal: the app started under `env` (an `env` argument
/// list) at 80x24, the oracle teaches (`o`, faster with `+`), then steps until the robot
/// carries; at 80x24 and at 60x18 every thing is on screen and the carried object reads
/// whole, and `check` looks at the screen (its text and the pane with escape codes).
/// Quitting (q, y) exits 0 with the terminal restored: the normal screen, the cursor
/// shown, the line discipline cooked again (icanon, echo).
fn large_room_on_a_plain_terminal(name: &str, env: &str, check: impl Fn(&str, &str, &str)) {
    let bin = env!("CARGO_BIN_EXE_sorter");
    let layout = concat!(env!("CARGO_MANIFEST_DIR"), "/layouts/large.toml");
    let dir = scratch(name);
    // a script, so that the quoting stays readable; the shell reports the tty after exit
    let script = dir.join("run.sh");
    std::fs::write(
        &script,
        format!(
            "cd \"{}\" || exit 1\n\
             env -u COLORTERM -u NO_COLOR {env} \"{bin}\" tui --layout \"{layout}\" --seed 4 --train-episodes 2\n\
             echo \"EXIT=$? TTY=$(stty -a | tr ' ;' '\\n\\n' | grep -x -e icanon -e -icanon -e echo -e -echo | tr '\\n' ' ')\"\n\
             sleep 60\n",
            dir.display()
        ),
    )
    .unwrap();
    if !tmux_available() {
        return;
    }
    let t = Tmux::start(&format!("sh \"{}\"", script.display()), 80, 24);
    t.wait_for("the teaching screen", |s| {
        s.contains("Training episode 1 of 2")
    });
    train_fast(&t, true);
    t.press_until("Space", "the robot carrying", |s| carried(s).is_some());
    for (w, h) in [(80u16, 24u16), (60, 18)] {
        let size = format!("{w}x{h}");
        resize(&t, w, h);
        // until redrawn: tmux cuts the old lines at once, the app redraws on SIGWINCH
        let s = t.wait_for(&format!("every thing whole at {size}"), |s| {
            s.lines().count() == usize::from(h)
                && s.lines().all(|l| l.chars().count() <= usize::from(w))
                && LARGE_ROOM_THINGS.iter().all(|thing| shows_token(s, thing))
                && carried(s).is_some()
        });
        check(&size, &s, &settled_pane(&t));
    }
    let s = quit(&t);
    assert!(
        s.contains("EXIT=0 TTY=icanon echo"),
        "exit status or tty:\n{s}"
    );
    let flags = t.tmux(&[
        "display-message",
        "-p",
        "-t",
        t.name(),
        "#{alternate_on} #{cursor_flag} #{mouse_standard_flag} #{mouse_sgr_flag}",
    ]);
    assert_eq!(
        flags.trim(),
        "0 1 0 0",
        "alternate screen off, cursor shown, no mouse reports:\n{s}"
    );
    assert!(!shows_token(&s, "B1"), "the room is still drawn:\n{s}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn tui_e2e_large_room_on_a_16_colour_terminal() {
    large_room_on_a_plain_terminal("sixteen", "TERM=xterm-16color", |size, _, pane| {
        for code in ["38;5;", "38;2;", "48;5;", "48;2;"] {
            assert!(
                !pane.contains(code),
                "{code} at {size} under xterm-16color:\n{pane:?}"
            );
        }
        assert!(
            pane.contains("\x1b[3") || pane.contains("\x1b[9"),
            "no colour at all at {size}:\n{pane:?}"
        );
    });
}

#[test]
fn tui_e2e_large_room_in_the_c_locale() {
    large_room_on_a_plain_terminal("c-locale", "LC_ALL=C TERM=xterm-256color", |size, s, _| {
        assert!(s.is_ascii(), "not ASCII at {size} under LC_ALL=C:\n{s}");
        assert!(
            s.contains("+-") && s.contains('|'),
            "ASCII borders at {size}:\n{s}"
        );
    });
}

/// A teacher who errs half the time and the paper's confidence: the robot drops into a
/// wrong basket now and then. The history finds such an episode, the replay steps back
/// to the drop, and `w` says why the robot did it.
#[test]
fn tui_e2e_replay_steps_back_to_a_wrong_drop_and_explains_it() {
    let bin = env!("CARGO_BIN_EXE_sorter");
    let dir = scratch("replay");
    if !tmux_available() {
        return;
    }
    let t = Tmux::start(
        &format!(
            "cd \"{}\" && \"{bin}\" tui --teacher noisy:0.5 --confidence margin --seed 5; sleep 60",
            dir.display()
        ),
        120,
        40,
    );
    t.wait_for("the teaching screen", |s| s.contains("Training episode 1"));
    train_fast(&t, false);
    t.keys(&["f"]);
    // the history opens once the fast-forward of 100 episodes is over
    t.press_until("h", "the history", |s| s.contains("History of episodes"));
    let s = t.press_until("x", "the episodes with a wrong drop", |s| {
        s.contains("with a wrong drop")
    });
    let newest = s
        .lines()
        .find(|l| l.contains("> "))
        .expect("a selected row");
    assert!(
        newest.contains(" test "),
        "the robot's own episode: {newest}"
    );
    t.keys(&["Enter"]);
    t.wait_for("the replay", |s| s.contains("Replay of episode"));
    t.keys(&["End"]);
    let s = t.press_until("Left", "the wrong drop", |s| s.contains("(WRONG DROP)"));
    let drop = s
        .lines()
        .find(|l| l.contains("(WRONG DROP)"))
        .unwrap()
        .to_string();
    assert!(
        ["Drop by pi", "Drop by Phi", "Drop by Q"]
            .iter()
            .any(|d| drop.contains(d)),
        "the robot dropped: {drop}"
    );
    t.keys(&["w"]);
    let s = t.wait_for("the explanation", |s| s.contains(" won "));
    assert!(s.contains("(WRONG DROP)"), "still at the drop:\n{s}");
    t.keys(&["Escape"]);
    t.wait_for("the history again", |s| s.contains("with a wrong drop"));
    t.keys(&["Escape"]);
    t.keys(&["C-c"]);
}

#[test]
fn tui_e2e_a_second_session_leaves_the_first_ones_autosave_and_offers_it() {
    let Some((t, dir)) = app_in_tmux(
        "twice",
        "--seed 4 --train-episodes 2 --teacher oracle",
        false,
    ) else {
        return;
    };
    train_fast(&t, false);
    quit(&t);
    drop(t);
    let first = only_autosave(&dir);
    let episodes = sorter::save::load(&first).unwrap().episode();
    assert!(
        episodes >= 2,
        "the training's episodes are in it: {episodes}"
    );

    // the next session offers the first one on its first screen; Esc starts afresh
    let t = app_again_in(&dir, "--seed 9 --train-episodes 2 --teacher oracle");
    let s = t.wait_for("the offer to resume", |s| {
        s.contains("Resume the last session?")
    });
    assert!(
        s.contains(&format!("at episode {}", episodes + 1)) && s.contains("just now"),
        "{s}"
    );
    // (the `+` keys wait until Esc is read: an ESC that a key follows at once reads as
    // Alt with that key)
    t.keys(&["Escape"]);
    t.wait_for("the offer closed", |s| {
        !s.contains("Resume the last session?")
    });
    train_fast(&t, false);
    quit(&t);
    drop(t);
    let both = autosaves(&dir);
    assert_eq!(both.len(), 2, "a file each: {both:?}");
    // (two sessions started in one second are T.toml and T-2.toml, which sort the other
    // way round)
    assert!(
        both.contains(&first),
        "the first session's file is kept: {both:?}"
    );
    let again = sorter::save::load(&first).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(again.episode(), episodes, "and unchanged");

    // a third session resumes the newest on Enter and goes on in its file
    let t = app_again_in(&dir, "");
    t.wait_for("the offer to resume", |s| {
        s.contains("Resume the last session?")
    });
    t.keys(&["Enter"]);
    t.wait_for("the resumed session", |s| s.contains("after training"));
    t.keys(&["q"]);
    let s = t.wait_for("the exit status", |s| s.contains("EXIT="));
    assert!(s.contains("EXIT=0"), "{s}");
    assert_eq!(autosaves(&dir), both, "resuming adds no file");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn tui_e2e_a_save_shows_saved_to_within_300_ms() {
    let Some((t, dir)) = app_in_tmux("quick", "--seed 2 --train-episodes 1", false) else {
        return;
    };
    t.wait_for("the teaching screen", |s| {
        s.contains("Training episode 1 of 1")
    });
    t.keys(&["s"]);
    t.wait_for("the save window", |s| s.contains("Save the session"));
    for _ in 0.."session".len() {
        t.keys(&["BSpace"]);
    }
    t.keys(&["-l", "quick"]);
    t.wait_for("the name typed", |s| s.contains("saves/quick.toml"));
    let pressed = std::time::Instant::now();
    t.keys(&["Enter"]);
    let s = t.wait_within("saved to", std::time::Duration::from_secs(5), |s| {
        s.contains("saved to saves/quick.toml")
    });
    let took = pressed.elapsed();
    assert!(
        took < std::time::Duration::from_millis(300),
        "`saved to` took {took:?}:\n{s}"
    );
    assert!(dir.join("saves/quick.toml").is_file());
    t.keys(&["q"]);
    t.wait_for("the exit status", |s| s.contains("EXIT="));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A left click on `name` in the room as the pane shows it, in xterm's SGR encoding (the
/// bytes a terminal sends), press and release.
fn click(t: &Tmux, name: &str) {
    let s = t.screen();
    let at = screen::word_at(&s, name, 60).unwrap_or_else(|| panic!("no {name} in:\n{s}"));
    let bytes = String::from_utf8(screen::sgr_click(at)).unwrap();
    t.keys(&["-l", &bytes]);
}

/// Points at the thing on `name` by clicks: one to aim where the pointer is elsewhere, one
/// to point. Returns the screen once the step is taken, and the clicks.
fn point_by_clicks(t: &Tmux, name: &str) -> (String, u32) {
    let s = t.screen();
    let before = step(&s).unwrap();
    let mut clicks = 0;
    let pointed = format!(">{name}<");
    if !s.contains(&pointed) {
        click(t, name);
        clicks += 1;
        t.wait_for(&pointed, |s| s.contains(&pointed));
    }
    click(t, name);
    let s = t.wait_for("the step the click took", |s| {
        step(s).is_some_and(|n| n != before)
    });
    (s, clicks + 1)
}

fn mouse_flags(t: &Tmux) -> String {
    let format = "#{alternate_on} #{cursor_flag} #{mouse_standard_flag} #{mouse_sgr_flag}";
    t.tmux(&["display-message", "-p", "-t", t.name(), format])
        .trim()
        .to_string()
}

#[test]
fn tui_e2e_clicks_teach_an_episode_and_sigterm_stops_the_mouse() {
    let Some((t, dir)) = app_in_tmux("mouse", "--seed 3 --train-episodes 2", false) else {
        return;
    };
    t.wait_for("the teaching screen", |s| {
        s.contains("Training episode 1 of 2") && shows_token(s, "B3")
    });
    assert_eq!(mouse_flags(&t), "1 0 1 1", "the app asks for SGR clicks");
    // each object to the basket below it: P1-P3 hold O1-O3, P4-P6 hold B1-B3
    let mut clicks = 0;
    for i in 1..=3 {
        let (s, c) = point_by_clicks(&t, &format!("P{i}"));
        clicks += c;
        if status(&s).contains(&format!("Goto(O{i})")) {
            let (s, c) = point_by_clicks(&t, &format!("P{i}"));
            clicks += c;
            assert!(status(&s).contains("Pickup by teacher"), "{s}");
        }
        let (s, c) = point_by_clicks(&t, &format!("P{}", i + 3));
        clicks += c;
        assert!(
            status(&s).contains(&format!("Goto(B{i}) by teacher")),
            "{s}"
        );
        let (s, c) = point_by_clicks(&t, &format!("P{}", i + 3));
        clicks += c;
        if i < 3 {
            assert!(status(&s).contains("Drop by teacher"), "{s}");
        } else {
            assert!(s.contains("A key starts episode 2."), "{s}");
        }
    }
    // the TestBackend script of tui::mouse::tests takes as many for this episode
    println!("episode 1 of the classic room taught by {clicks} clicks in tmux");
    assert!(clicks <= 18, "{clicks} clicks for the episode");
    // a click lets go of the episode's end, as a key does
    click(&t, "P1");
    t.wait_for("episode 2", |s| s.contains("Training episode 2 of 2"));
    // SIGTERM: the app ends, and the terminal is back, mouse reports off
    let shell = t.tmux(&["display-message", "-p", "-t", t.name(), "#{pane_pid}"]);
    let app = Command::new("pgrep")
        .args(["-P", shell.trim()])
        .output()
        .unwrap();
    let pid = String::from_utf8_lossy(&app.stdout).trim().to_string();
    assert!(!pid.is_empty(), "the app's process");
    let killed = Command::new("kill").args(["-TERM", &pid]).status().unwrap();
    assert!(killed.success());
    let s = t.wait_for("the exit status", |s| s.contains("EXIT="));
    assert!(s.contains("EXIT=143"), "{s}");
    assert_eq!(mouse_flags(&t), "0 1 0 0", "the terminal restored:\n{s}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn tui_e2e_the_robot_asks_and_a_person_lets_it_decide() {
    let Some((t, _dir)) = app_in_tmux("e2e-ask", "--ask-budget 1", false) else {
        return;
    };
    train_fast(&t, true);
    // Enter finishes episodes until the robot stops at its question
    let asked = t.press_until("Enter", "the robot's question", |s| s.contains("asks:"));
    assert!(
        asked.contains("y ") && asked.contains("Esc") && asked.contains("n no"),
        "{asked}"
    );
    t.keys(&["n"]);
    t.wait_for("where to point", |s| s.contains("point where"));
    t.keys(&["Escape"]);
    let after = t.wait_for("the answer", |s| s.contains("answered"));
    assert!(
        after.contains("let it decide") && !after.contains("asks:"),
        "{after}"
    );
    let end = quit(&t);
    assert!(end.contains("EXIT=0"), "{end}");
}

//! `sorter run` end to end: figures, determinism and bad input, through the real binary.

use crate::common;
use common::{file as tmp, one_line_error, sorter, usage_error};

/// Runs the binary and expects success (else fails with its stderr).
fn succeeds(args: &[&str]) -> std::process::Output {
    let out = sorter(args);
    assert!(out.status.success(), "{}", common::text(&out.stderr));
    out
}

/// Mean steps over the last `n` CSV rows, and the mean optimum.
fn tail_means(csv: &str, n: usize) -> (f64, f64) {
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let tail = &rows[rows.len() - n..];
    let mean = |i: usize| {
        tail.iter()
            .map(|r| r[i].parse::<f64>().unwrap())
            .sum::<f64>()
            / n as f64
    };
    (mean(3), mean(4))
}

#[test]
fn fixed_start_reaches_the_optimum_and_is_deterministic() {
    let (a, b) = (tmp("a.csv"), tmp("b.csv"));
    let args = |p: &std::path::Path| {
        vec![
            "run",
            "--agent",
            "q",
            "--start",
            "fixed",
            "--episodes",
            "3000",
            "--seed",
            "1",
            "--csv",
        ]
        .into_iter()
        .map(String::from)
        .chain([p.display().to_string()])
        .collect::<Vec<_>>()
    };
    for p in [&a, &b] {
        let argv = args(p);
        let out = succeeds(&argv.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(
            String::from_utf8_lossy(&out.stdout)
                .contains("3000 episodes after training; last 100: mean return")
        );
    }
    let (ta, tb) = (
        std::fs::read_to_string(&a).unwrap(),
        std::fs::read_to_string(&b).unwrap(),
    );
    assert_eq!(ta, tb, "same seed, same bytes");
    assert!(ta.starts_with(sorter::experiment::CSV_HEADER));
    assert_eq!(
        ta.lines().count(),
        1 + 6 + 3000,
        "header, 6 training episodes, 3000 alone"
    );
    assert!(
        ta.lines().nth(6).unwrap().contains(",train,")
            && ta.lines().nth(7).unwrap().contains(",test,")
    );
    let (steps, optimal) = tail_means(&ta, 100);
    assert!(
        steps <= 1.1 * optimal,
        "mean steps {steps} vs optimal {optimal}"
    );
    // a different seed is a different run
    let out = sorter(&[
        "run",
        "--start",
        "fixed",
        "--episodes",
        "50",
        "--seed",
        "2",
        "--csv",
        tmp("c.csv").to_str().unwrap(),
    ]);
    assert!(out.status.success());
    assert_ne!(
        std::fs::read_to_string(tmp("c.csv"))
            .unwrap()
            .lines()
            .nth(1),
        ta.lines().nth(1)
    );
}

#[test]
fn a_run_that_may_ask_says_how_many_questions_it_asked() {
    let out = succeeds(&[
        "run",
        "--agent",
        "if",
        "--seed",
        "1",
        "--teacher",
        "noisy:0.3",
        "--episodes",
        "30",
        "--ask-budget",
        "3",
    ]);
    let text = common::text(&out.stdout);
    let line = text
        .lines()
        .find(|l| l.starts_with("questions asked "))
        .unwrap_or_else(|| panic!("no questions line in {text}"));
    let asked: u32 = line["questions asked ".len()..]
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(asked <= 3 && line.ends_with(" of a budget of 3"), "{line}");
    // with no budget the line is not there
    let quiet = succeeds(&["run", "--agent", "if", "--seed", "1", "--episodes", "5"]);
    assert!(!common::text(&quiet.stdout).contains("questions asked"));
}

#[test]
fn large_room_runs() {
    succeeds(&[
        "run",
        "--layout",
        "layouts/large.toml",
        "--episodes",
        "200",
        "--seed",
        "3",
    ]);
}

#[test]
fn a_near_miss_pointing_teacher_runs_and_is_deterministic() {
    let runs: Vec<String> = (0..2)
        .map(|_| {
            let out = succeeds(&["run", "--teacher", "pointing:0.3", "--seed", "1"]);
            String::from_utf8_lossy(&out.stdout).into_owned()
        })
        .collect();
    assert!(
        runs[0].contains("1000 episodes after training; last 100: mean return"),
        "{}",
        runs[0]
    );
    assert_eq!(runs[0], runs[1]);
    one_line_error(
        &sorter(&["run", "--teacher", "pointing:1.5"]),
        "expected oracle, noisy:P or pointing:P with 0 <= P <= 1, found `pointing:1.5`",
    );
    // the app takes it too (and then asks for a terminal, which a test's pipe is not)
    one_line_error(
        &sorter(&["tui", "--teacher", "pointing:0.3"]),
        "the app needs a terminal",
    );
}

#[test]
fn bad_input_is_one_clear_line() {
    // what the parser refuses: the error first, clap's usage of the command and the
    // pointer to its own help below it
    usage_error(
        &sorter(&["run", "--agent", "robot"]),
        "expected one of q, pi, phi, if",
        "sorter run",
    );
    // a message clap ends in a colon says what it lists on its own line
    usage_error(
        &sorter(&["serve", "--audience-keys", "keys"]),
        "the following required arguments were not provided: --present",
        "sorter serve",
    );
    usage_error(
        &sorter(&["run", "--episodes", "many"]),
        "--episodes",
        "sorter run",
    );
    // negative and malformed numbers are explained, not taken for flags
    usage_error(
        &sorter(&["run", "--seed", "-1"]),
        "expected a whole number (0, 1, 2, ...), found `-1`",
        "sorter run",
    );
    usage_error(
        &sorter(&["run", "--episodes", "2.5"]),
        "found `2.5`",
        "sorter run",
    );
    one_line_error(
        &sorter(&["run", "--agent", "if", "--train-episodes", "0"]),
        "--train-episodes 0 with --agent if: expected at least 1",
    );
    usage_error(
        &sorter(&["run", "--start", "blocks:0"]),
        "blocks:N",
        "sorter run",
    );
    usage_error(
        &sorter(&["run", "--frobnicate"]),
        "--frobnicate",
        "sorter run",
    );
    // clap's tip stays, and the pointer is the help of the command in use
    usage_error(
        &sorter(&["run", "--agnet", "q"]),
        "tip: a similar argument exists: '--agent'",
        "sorter run",
    );
    usage_error(
        &sorter(&["tu"]),
        "tip: a similar subcommand exists: 'tui'",
        "sorter",
    );
    one_line_error(
        &sorter(&["tui", "--load", "Cargo.toml"]),
        "Cargo.toml: not a saved session",
    );
    one_line_error(
        &sorter(&["run", "--layout", "no/such.toml"]),
        "no/such.toml: cannot read layout",
    );
    let bad = tmp("bad.toml");
    std::fs::write(&bad, "name = \"x\"\nobjects = 3\nbaskets = [\n").unwrap();
    one_line_error(
        &sorter(&["run", "--layout", bad.to_str().unwrap()]),
        "bad.toml:3:",
    );
    let inconsistent = tmp("inconsistent.toml");
    let text = std::fs::read_to_string("layouts/classic.toml")
        .unwrap()
        .replace("objects = 3", "objects = 5");
    std::fs::write(&inconsistent, text).unwrap();
    one_line_error(
        &sorter(&["run", "--layout", inconsistent.to_str().unwrap()]),
        "8 things need at least 8 positions",
    );
    // an unwritable CSV fails before the run, naming the file
    one_line_error(
        &sorter(&["run", "--episodes", "5", "--csv", "/no/such/dir/x.csv"]),
        "/no/such/dir/x.csv: cannot write CSV",
    );
}

#[test]
fn decisions_are_recorded_model_by_model() {
    let path = tmp("decisions.csv");
    let episodes = tmp("episodes.csv");
    let p = path.to_str().unwrap();
    succeeds(&[
        "run",
        "--agent",
        "if",
        "--episodes",
        "5",
        "--seed",
        "4",
        "--decisions",
        p,
        "--csv",
        episodes.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(sorter::experiment::DECISIONS_HEADER));
    assert_eq!(
        sorter::experiment::DECISIONS_HEADER,
        "episode,step,return,wrong_drops,reward,chosen,winner,tie,vetoed,model,confidence,proposal,distribution"
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    // three models per decision, in the tie order, one decision per post-training step
    assert_eq!(rows.len() % 3, 0);
    let test: Vec<Vec<String>> = std::fs::read_to_string(&episodes)
        .unwrap()
        .lines()
        .filter(|l| l.contains(",test,"))
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    let test_steps: usize = test.iter().map(|r| r[3].parse::<usize>().unwrap()).sum();
    assert_eq!(rows.len() / 3, test_steps);
    // the return and wrong drops of an episode's last decision are the episode's own
    for e in &test {
        let last = rows.iter().rfind(|r| r[0] == e[1]).unwrap();
        let ret: f64 = last[2].parse().unwrap();
        assert_eq!(ret, e[5].parse::<f64>().unwrap(), "episode {}", e[1]);
        assert_eq!(last[3], e[6], "episode {}", e[1]);
    }
    let mut ret = 0.0;
    for d in rows.chunks(3) {
        // the return so far is the sum of the rewards so far
        ret = if d[0][1] == "0" { 0.0 } else { ret } + d[0][4].parse::<f64>().unwrap();
        assert_eq!(d[0][2].parse::<f64>().unwrap(), ret, "{d:?}");
        let models: Vec<&str> = d.iter().map(|r| r[9]).collect();
        assert_eq!(models, ["pi", "Phi", "Q"]);
        let conf: Vec<f64> = d.iter().map(|r| r[10].parse().unwrap()).collect();
        let best = conf.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let winner = d[0][6];
        let w = models.iter().position(|m| *m == winner).unwrap();
        // the winner is the most confident (the tie order is tested in agent::confidence)
        assert!((conf[w] - best).abs() < 1e-6, "{d:?}");
        // an instruction model that wins acts on its proposal
        if winner != "Q" {
            assert_eq!(d[w][11], d[w][5], "{d:?}");
        }
        // each distribution sums to one
        for r in d {
            let total: f64 = r[12]
                .split(' ')
                .map(|kv| kv.rsplit('=').next().unwrap().parse::<f64>().unwrap())
                .sum();
            assert!((total - 1.0).abs() < 1e-3, "{r:?}");
        }
    }
}

#[test]
fn a_run_saved_and_loaded_goes_on_as_if_it_had_never_stopped() {
    let (whole, saved, resumed) = (tmp("whole.csv"), tmp("s.toml"), tmp("resumed.csv"));
    let common = ["run", "--teacher", "noisy:0.3", "--seed", "3"];
    let path = |p: &std::path::Path| p.to_str().unwrap().to_string();
    succeeds(&[&common[..], &["--episodes", "50", "--csv", &path(&whole)]].concat());
    succeeds(&[&common[..], &["--episodes", "20", "--save", &path(&saved)]].concat());
    succeeds(&[
        "run",
        "--load",
        &path(&saved),
        "--episodes",
        "30",
        "--csv",
        &path(&resumed),
    ]);
    assert_eq!(
        std::fs::read_to_string(&whole).unwrap(),
        std::fs::read_to_string(&resumed).unwrap()
    );
    // a loaded session keeps its own seed: the flag that would change it is refused
    let out = sorter(&["run", "--load", &path(&saved), "--seed", "4"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot be used with"));
}

#[test]
fn sorter_alone_takes_the_app_s_flags() {
    // accepted: the app then asks for a terminal, which a test's pipe is not
    let out = sorter(&["--teacher", "oracle", "--seed", "3", "--ascii"]);
    one_line_error(&out, "the app needs a terminal");
    assert_eq!(out.status.code(), Some(1));
    // a flag of `run` is not one of the app's
    usage_error(&sorter(&["--agent", "if"]), "--agent", "sorter");
}

#[test]
fn taught_in_the_classic_room_the_robot_sorts_the_large_one_without_new_teaching() {
    let csv = tmp("transfer.csv");
    succeeds(&[
        "run",
        "--train-layout",
        "classic",
        "--layout",
        "layouts/large.toml",
        "--seed",
        "3",
        "--episodes",
        "60",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<Vec<&str>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 6 + 60);
    // numbered on from the taught episodes; the classic room's optimum is 11 or 12, the
    // large room's (4 objects) 15 or 16
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r[1], i.to_string());
        let optimal: u32 = r[4].parse().unwrap();
        let large = (15..=16).contains(&optimal);
        assert_eq!(large, r[2] == "test", "row {i}: {r:?}");
    }
    // no wrong drop in the last 20 episodes (seed 3, measured: none in all 60)
    let wrong: u32 = rows[46..]
        .iter()
        .map(|r| r[6].parse::<u32>().unwrap())
        .sum();
    assert_eq!(wrong, 0);
    let _ = std::fs::remove_file(&csv);
}

/// `--explain` adds a quoted `why` column and nothing else: the other columns are the
/// bytes of a run without it, whose first row is the one the README shows (its models
/// learned after the teaching's review).
#[test]
fn explain_adds_a_why_column_and_leaves_the_rest_unchanged() {
    let (plain, why) = (tmp("plain.csv"), tmp("why.csv"));
    let run = |path: &std::path::Path, explain: bool| {
        let mut args = vec!["run", "--agent", "if", "--episodes", "3", "--seed", "4"];
        args.extend(["--decisions", path.to_str().unwrap()]);
        if explain {
            args.push("--explain");
        }
        succeeds(&args);
        std::fs::read_to_string(path).unwrap()
    };
    let (plain, why) = (run(&plain, false), run(&why, true));
    let first = "6,0,-1,0,-1,Pickup,pi,false,,pi,0.516902,Pickup,Pickup=0.6687 Goto(O1)=0.1518 Goto(O2)=0.1518 Goto(B1)=0.0092 Goto(B2)=0.0092 Goto(B3)=0.0092";
    assert_eq!(plain.lines().nth(1), Some(first));
    let mut lines = why.lines();
    let header = format!("{},why", sorter::experiment::DECISIONS_HEADER);
    assert_eq!(lines.next(), Some(header.as_str()));
    let mut stripped = format!("{}\n", sorter::experiment::DECISIONS_HEADER);
    for line in lines {
        // the why field is the only quoted one, and the last
        let at = line.find(",\"").expect("a quoted why field");
        let (row, field) = (&line[..at], &line[at + 1..]);
        assert!(field.len() >= 2 && field.ends_with('"'), "{line}");
        assert!(!field[1..field.len() - 1].contains('"'), "{line}");
        let cells: Vec<&str> = row.split(',').collect();
        assert_eq!(cells.len(), 13, "{line}");
        // the winner's row says who won; pi and Phi give their reasons, Q its values
        if cells[9] == cells[6] {
            assert!(field.starts_with(&format!("\"{} won", cells[6])), "{line}");
        }
        match cells[9] {
            "pi" | "Phi" => assert!(field.contains(" over "), "{line}"),
            _ => assert!(field.contains(" Q=") && field.contains(" n="), "{line}"),
        }
        stripped.push_str(row);
        stripped.push('\n');
    }
    assert_eq!(stripped, plain);
    assert!(why.contains("Pickup over Goto(O1) by +9.35"), "{why}");
}

#[test]
fn explain_needs_decisions() {
    let out = sorter(&["run", "--episodes", "1", "--explain"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--decisions"));
}

#[test]
fn explain_prints_a_saved_episode_s_decisions_and_refuses_what_is_not_there() {
    let dir = common::dir("explain");
    let save = dir.join("s.toml");
    let save_arg = save.to_str().unwrap();
    let out = common::sorter(&[
        "run",
        "--teacher",
        "noisy:0.3",
        "--episodes",
        "4",
        "--save",
        save_arg,
    ]);
    assert!(out.status.success(), "{}", common::text(&out.stderr));
    let out = common::sorter(&["explain", "--load", save_arg, "--episode", "8"]);
    assert!(out.status.success(), "{}", common::text(&out.stderr));
    let text = common::text(&out.stdout);
    assert!(text.starts_with("episode 8 (test): return "), "{text}");
    assert!(text.contains("room: robot at ") && text.contains("why:") && text.contains(" won "));
    assert!(text.contains("  pi  confidence ") && text.contains("  Q   confidence "));
    // a taught episode: the teacher's gestures read both ways
    let out = common::sorter(&[
        "explain",
        "--load",
        save_arg,
        "--episode",
        "1",
        "--step",
        "1",
    ]);
    let text = common::text(&out.stdout);
    assert!(
        text.contains("step 1/") && text.contains("gesture: pointed at "),
        "{text}"
    );
    assert!(!text.contains("step 2/"), "{text}");
    for (args, needle) in [
        (vec!["--episode", "11"], "expected an episode from 1 to 10"),
        (vec!["--episode", "0"], "expected an episode from 1 to 10"),
        (
            vec!["--episode", "2", "--step", "99"],
            "expected a step from 1 to",
        ),
    ] {
        let mut all = vec!["explain", "--load", save_arg];
        all.extend(args);
        let out = common::sorter(&all);
        common::one_line_error(&out, needle);
    }
    let out = common::sorter(&["explain", "--load", "/nonexistent.toml", "--episode", "1"]);
    common::one_line_error(&out, "/nonexistent.toml");
}

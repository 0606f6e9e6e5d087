//! Bad input through the real binary: odd flag values, outputs that cannot be written,
//! layouts and Markov logic files at the edges, stdout that goes away. Each gives one
//! clear line on stderr and a non-zero exit (or runs correctly), never a panic, and fails
//! before a long computation rather than after it.

use crate::common::{FAST, dir, file_in, one_line_error, sorter, sorter_within, text};
use std::io::Read;
use std::path::Path;
use std::process::{Command, Stdio};

#[test]
fn episode_counts_that_overflow_are_refused() {
    // training + episodes wrapped around u32 (a panic in a debug build)
    let out = sorter_within(
        FAST,
        &[
            "run",
            "--episodes",
            "4294967295",
            "--train-episodes",
            "4294967295",
        ],
    );
    one_line_error(&out, "expected at most 4294967295 episodes in all");
    let out = sorter_within(
        FAST,
        &[
            "experiment",
            "exp2",
            "--episodes",
            "4294967295",
            "--train-episodes",
            "1",
        ],
    );
    one_line_error(&out, "expected at most 4294967295 episodes in all");
}

#[test]
fn a_run_with_no_episodes_after_training_prints_no_nan() {
    let out = sorter(&[
        "run",
        "--episodes",
        "0",
        "--train-episodes",
        "1",
        "--agent",
        "q",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(text(&out.stdout), "0 episodes after training\n");
}

#[test]
fn outputs_that_cannot_be_written_fail_before_the_run() {
    let d = dir("outputs");
    let missing = d.join("no/such/x.csv");
    let missing = missing.to_str().unwrap();
    let folder = d.to_str().unwrap();
    // each of these runs would take hours: the refusal must come first
    let long = ["run", "--episodes", "4000000000", "--agent", "q"];
    for (flag, path, what, why) in [
        ("--csv", missing, "cannot write CSV", "no folder"),
        (
            "--csv",
            folder,
            "cannot write CSV",
            "expected a regular file or a new path, found a folder",
        ),
        (
            "--decisions",
            missing,
            "cannot write the decisions",
            "no folder",
        ),
        (
            "--decisions",
            folder,
            "cannot write the decisions",
            "expected a regular file or a new path, found a folder",
        ),
    ] {
        let mut args = long.to_vec();
        args.extend([flag, path]);
        let out = sorter_within(FAST, &args);
        one_line_error(&out, &format!("{path}: {what}: {why}"));
    }
    // one file for both outputs
    let both = d.join("both.csv");
    let both = both.to_str().unwrap();
    let mut args = long.to_vec();
    args.extend(["--csv", both, "--decisions", both]);
    one_line_error(
        &sorter_within(FAST, &args),
        "--csv and --decisions both name",
    );
    // an experiment's --out that is a file
    let file = d.join("a-file");
    std::fs::write(&file, "x").unwrap();
    let out = sorter_within(
        FAST,
        &[
            "experiment",
            "confidence",
            "--episodes",
            "4000000000",
            "--out",
            file.to_str().unwrap(),
        ],
    );
    one_line_error(&out, "cannot create folder");
    assert_eq!(std::fs::read(&file).unwrap(), b"x");
    // nothing was left behind
    let left: Vec<_> = std::fs::read_dir(&d).unwrap().collect();
    assert_eq!(left.len(), 1, "{left:?}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn experiment_flags_at_the_edges() {
    // collecting 2^64 - 1 seeds was a capacity-overflow panic
    let out = sorter_within(
        FAST,
        &[
            "experiment",
            "confidence",
            "--seeds",
            "18446744073709551615",
        ],
    );
    one_line_error(
        &out,
        "expected from 1 to 10000 seeds, found 18446744073709551615",
    );
    one_line_error(
        &sorter(&["experiment", "confidence", "--seeds", "0"]),
        "expected from 1 to 10000 seeds, found 0",
    );
    // a range is counted before it is collected
    one_line_error(
        &sorter_within(
            FAST,
            &[
                "experiment",
                "confidence",
                "--seeds",
                "5..18446744073709551615",
            ],
        ),
        "expected from 1 to 10000 seeds, found more",
    );
    // no episode after training made a table of NaN
    one_line_error(
        &sorter(&["experiment", "confidence", "--episodes", "0"]),
        "--episodes must be at least 1",
    );
}

#[test]
fn stdout_that_goes_away_is_no_panic() {
    // a reader that has gone (`sorter mln help | head -0`)
    let mut child = Command::new(env!("CARGO_BIN_EXE_sorter"))
        .args(["mln", "help"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    let status = child.wait().unwrap();
    assert!(!err.contains("panicked"), "{err}");
    assert!(status.success(), "{status}: {err}");
    // a full disk
    if let Ok(full) = std::fs::File::create("/dev/full") {
        let out = Command::new(env!("CARGO_BIN_EXE_sorter"))
            .args(["mln", "help"])
            .stdout(full)
            .output()
            .unwrap();
        one_line_error(&out, "cannot write to stdout");
    }
}

#[test]
fn the_app_without_a_terminal_says_so() {
    // stdout is a pipe here
    one_line_error(&sorter(&["tui"]), "the app needs a terminal");
    one_line_error(&sorter(&[]), "the app needs a terminal");
}

/// A run of the layout `text`, written to `name` in `d`, fails with one line: the file's
/// path, then `needle` (line:column and what is wrong).
fn bad_layout(d: &Path, name: &str, text: &str, needle: &str) {
    let path = file_in(d, name, text);
    one_line_error(
        &sorter(&["run", "--layout", &path, "--episodes", "1"]),
        &format!("{path}:{needle}"),
    );
}

#[test]
fn layouts_at_the_edges() {
    let d = dir("layouts");
    let classic = std::fs::read_to_string("layouts/classic.toml").unwrap();
    // (file, the classic room's text replaced, by, the error after the path)
    for (name, from, to, needle) in [
        (
            "c255.toml",
            "\"blue\"]",
            "\"c255\"]",
            "6:28: key `palette`: unknown colour `c255`",
        ),
        (
            "o01.toml",
            "O1 = \"P1\"",
            "O01 = \"P1\"",
            "48:7: key `placement.O01`: expected a thing O1..O3 or B1..B3",
        ),
        (
            "esc.toml",
            "name = \"classic\"",
            "name = \"\\u001b[2J\"",
            "2:8: key `name`: expected a name without control characters",
        ),
        // a value with an ESC that cleared the terminal the error was printed to
        (
            "esc-placement.toml",
            "O1 = \"P1\"",
            "O1 = \"P\\u001b[2J\"",
            "48:6: key `placement.O1`: no position named `P\\u{1b}[2J`",
        ),
    ] {
        bad_layout(&d, name, &classic.replace(from, to), needle);
    }
    let mut many = classic[..classic.find("[[positions]]").unwrap()].to_string();
    for k in 1..=300 {
        many.push_str(&format!(
            "[[positions]]\nname = \"P{k}\"\nx = {k}.0\ny = 0.0\n"
        ));
    }
    bad_layout(
        &d,
        "many.toml",
        &many,
        "17:1: key `positions`: expected at most 256 positions",
    );
    // an empty file: one line naming it
    bad_layout(&d, "empty.toml", "", "1:1: key `name`: missing");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_layout_or_mln_that_is_no_text_file_is_refused() {
    let d = dir("not-text");
    // a folder, a binary file: one line naming it
    one_line_error(
        &sorter(&["run", "--layout", d.to_str().unwrap()]),
        "cannot read layout",
    );
    let binary = d.join("binary.toml");
    std::fs::write(&binary, [0xff, 0xfe, 0x00]).unwrap();
    one_line_error(
        &sorter(&["run", "--layout", binary.to_str().unwrap()]),
        "binary.toml:1:1: cannot read layout: expected UTF-8 text",
    );
    // a device that never ends was read until memory ran out; now no device is read
    if Path::new("/dev/zero").exists() {
        one_line_error(
            &sorter_within(FAST, &["run", "--layout", "/dev/zero"]),
            "/dev/zero: cannot read layout: expected a regular file, found a character device",
        );
        // the engine's inputs too
        let out = d.join("zero.result");
        let infer = [
            "mln",
            "infer",
            "-i",
            "/dev/zero",
            "-r",
            out.to_str().unwrap(),
        ];
        one_line_error(
            &sorter_within(FAST, &[&infer[..], &["-q", "P"]].concat()),
            "/dev/zero: expected a regular file, found a character device",
        );
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// A layout, a `.mln`, a `.db` or a session file with a byte that is not UTF-8 on its
/// second line is refused at that line, its column and the byte's offset said.
#[test]
fn a_byte_that_is_not_utf8_is_placed_in_each_file() {
    let d = dir("not-utf8-files");
    let bad = |name: &str, text: &[u8]| {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let layout = bad("room.toml", b"name = \"r\"\nobjects = 3 # \xe9t\xff\n");
    let o = sorter(&["run", "--layout", &layout]);
    one_line_error(
        &o,
        "room.toml:2:15: cannot read layout: expected UTF-8 text, found the byte 0xE9 (at byte 25 of the file)",
    );
    let mln = bad("m.mln", b"P(t)\n1.0 P(\xffA)\n");
    let out = d.join("out");
    let out = out.to_str().unwrap();
    let o = sorter(&["mln", "infer", "-i", &mln, "-r", out, "-q", "P"]);
    one_line_error(
        &o,
        "m.mln:2:7: expected UTF-8 text, found the byte 0xFF (at byte 11 of the file)",
    );
    let db = bad("e.db", b"Smokes(Anna)\nSmokes(B\xc3)\n");
    let o = sorter(&[
        "mln", "infer", "-i", SMOKERS, "-e", &db, "-r", out, "-q", "Cancer",
    ]);
    one_line_error(
        &o,
        "e.db:2:9: expected UTF-8 text, found the byte 0xC3 (at byte 21 of the file)",
    );
    let session = bad("s.toml", b"format_version = 1\nseed = \"\xfe\"\n");
    let o = sorter(&["run", "--load", &session, "--episodes", "0"]);
    one_line_error(
        &o,
        "s.toml: not a saved session (it is not UTF-8 text: line 2, column 9, the byte 0xFE at byte 27 of the file)",
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// A value of 100,000 characters in a layout, a `.mln`, a `.db` or a session file is
/// echoed by its first 120 characters and its length, on a line of at most 300.
#[test]
fn a_long_value_is_cut_with_its_length() {
    let d = dir("long-values");
    let long = "A".repeat(100_000);
    // the value as the message quotes it, its quotes counted when they are part of it
    let check = |o: &std::process::Output| {
        one_line_error(o, " characters)");
        assert!(text(&o.stderr).contains(" (10000"), "{}", text(&o.stderr));
        assert!(
            text(&o.stderr).contains(&"A".repeat(110)),
            "{}",
            text(&o.stderr)
        );
        assert!(
            !text(&o.stderr).contains(&"A".repeat(121)),
            "{}",
            text(&o.stderr)
        );
        assert!(
            text(&o.stderr).chars().count() <= 301,
            "{}",
            text(&o.stderr)
        );
    };
    let out = d.join("out");
    let out = out.to_str().unwrap();
    let mln = file_in(&d, "m.mln", format!("P(t)\n1.0 P(x) {long}\n"));
    check(&sorter(&["mln", "infer", "-i", &mln, "-r", out, "-q", "P"]));
    let db = file_in(&d, "e.db", format!("Smokes(a{long})\n"));
    check(&sorter(&[
        "mln", "infer", "-i", SMOKERS, "-e", &db, "-r", out, "-q", "Cancer",
    ]));
    let layout = file_in(
        &d,
        "room.toml",
        format!("name = \"r\"\nobjects = \"{long}\"\n"),
    );
    check(&sorter(&["run", "--layout", &layout]));
    let session = file_in(&d, "s.toml", format!("{long}\n"));
    check(&sorter(&["run", "--load", &session, "--episodes", "0"]));
    std::fs::remove_dir_all(&d).unwrap();
}

const SMOKERS: &str = "tests/data/mln/smokers.mln";

#[test]
fn mln_inference_at_the_edges() {
    let d = dir("mln-infer");
    let unsat = file_in(&d, "unsat.mln", "t = {A}\nP(t)\nP(x) ^ !P(x).\n");
    let empty = file_in(&d, "empty.db", "");
    let out = d.join("out.txt");
    let r = out.to_str().unwrap();
    // MaxWalkSAT wrote a state violating the hard formulas, with "cost inf", and exit 0
    one_line_error(
        &sorter(&[
            "mln", "infer", "-i", &unsat, "-e", &empty, "-r", r, "-q", "P", "-m",
        ]),
        "inconsistent: MaxWalkSAT found no state satisfying the hard formulas",
    );
    assert!(!out.exists());
    // an empty value for a file flag said ": not a file name"
    one_line_error(
        &sorter(&[
            "mln", "infer", "-i", &unsat, "-e", &empty, "-r", "", "-q", "P",
        ]),
        "usage: expected a value after -r, found ''",
    );
    // an output in a missing folder fails before the work
    let db = "tests/data/mln/smokers.db";
    let nowhere = d.join("no/such/out.txt");
    let nowhere = nowhere.to_str().unwrap();
    let infer = ["mln", "infer", "-i", SMOKERS, "-e", db, "-r", nowhere];
    one_line_error(
        &sorter(&[&infer[..], &["-q", "Smokes", "--samples", "1000000000"]].concat()),
        &format!("{nowhere}: no folder"),
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn structure_learning_options_that_search_nothing_are_refused() {
    // options that made it search nothing, or compare with NaN
    let d = dir("mln-struct");
    let goto = "tests/data/mln/goto.mln";
    let train = "tests/data/mln/goto1.db,tests/data/mln/goto2.db";
    let o = d.join("o.mln");
    let o = o.to_str().unwrap();
    let learnstruct = [
        "mln",
        "learnstruct",
        "-i",
        goto,
        "-t",
        train,
        "-o",
        o,
        "-ne",
        "Goto",
    ];
    for (flag, value, needle) in [
        (
            "--penalty",
            "nan",
            "expected a finite number after --penalty, found 'nan'",
        ),
        (
            "--penalty",
            "-inf",
            "expected a finite number after --penalty, found '-inf'",
        ),
        (
            "--beam",
            "0",
            "expected a number of at least 1 after --beam, found '0'",
        ),
        (
            "--max-literals",
            "0",
            "expected a number of at least 1 after --max-literals, found '0'",
        ),
    ] {
        one_line_error(
            &sorter(&[&learnstruct[..], &[flag, value]].concat()),
            needle,
        );
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn mln_files_at_the_edges() {
    let d = dir("mln-files");
    let empty = file_in(&d, "empty.db", "");
    let out = d.join("out.txt");
    let r = out.to_str().unwrap();
    // file errors with file:line:col
    let dupq = file_in(&d, "dupq.mln", "t = {A}\nP(t)\n1 EXIST x,x P(x)\n");
    one_line_error(
        &sorter(&[
            "mln", "infer", "-i", &dupq, "-e", &empty, "-r", r, "-q", "P",
        ]),
        &format!("{dupq}:3:11: expected each variable once after EXIST, found 'x' twice"),
    );
    // a byte-order mark before the first atom is read past
    let bom = file_in(&d, "bom.db", "\u{feff}Smokes(Anna)\n");
    let ok = sorter(&[
        "mln", "infer", "-i", SMOKERS, "-e", &bom, "-r", r, "-q", "Cancer", "--exact",
    ]);
    assert!(ok.status.success(), "{}", text(&ok.stderr));
    assert!(
        std::fs::read_to_string(&out)
            .unwrap()
            .contains("Cancer(Anna) 0.8176")
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn grounding_that_would_not_fit_is_refused_before_it_starts() {
    // 20^6 groundings of one formula: 3.9 GB and an abort, in every algorithm
    let d = dir("grounding");
    let consts: Vec<String> = (1..=20).map(|i| format!("C{i}")).collect();
    let chain = d.join("chain.mln");
    std::fs::write(
        &chain,
        format!(
            "t = {{{}}}\nR(t,t)\nS(t)\n1 R(a,b)^R(b,c)^R(c,d)^R(d,e)^R(e,f) => S(a)\n",
            consts.join(",")
        ),
    )
    .unwrap();
    let empty = d.join("empty.db");
    std::fs::write(&empty, "").unwrap();
    let (chain, empty) = (chain.to_str().unwrap(), empty.to_str().unwrap());
    let out = d.join("out");
    let out = out.to_str().unwrap();
    let refused = "grounding refused: 64000000 ground clauses (about 9.7 GB) exceed the limit of 500000; raise it with --max-ground-clauses N";
    for mode in ["--exact", "-ms", "-m"] {
        let args = [
            "mln", "infer", "-i", chain, "-e", empty, "-r", out, "-q", "R,S", mode,
        ];
        one_line_error(&sorter_within(FAST, &args), refused);
    }
    for learner in ["learnwts", "learnstruct"] {
        let args = [
            "mln", learner, "-i", chain, "-t", empty, "-o", out, "-ne", "S",
        ];
        one_line_error(&sorter_within(FAST, &args), refused);
    }
    // the limit is the user's: lowered, the smokers refuse; raised, they run
    let smokers = [
        "mln",
        "infer",
        "-i",
        "tests/data/mln/smokers.mln",
        "-e",
        "tests/data/mln/smokers.db",
        "-r",
        out,
        "-q",
        "Cancer",
        "--exact",
        "--max-ground-clauses",
    ];
    one_line_error(
        &sorter(&[&smokers[..], &["10"]].concat()),
        "ground clauses (about",
    );
    let ok = sorter(&[&smokers[..], &["1000"]].concat());
    assert!(ok.status.success(), "{}", text(&ok.stderr));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn words_that_are_not_utf8_are_no_panic() {
    use std::os::unix::ffi::OsStrExt;
    let odd = std::ffi::OsStr::from_bytes(b"o\xff");
    // a bad first word is clap's one-line error
    let o = Command::new(env!("CARGO_BIN_EXE_sorter"))
        .arg(odd)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(!text(&o.stderr).contains("panicked"), "{}", text(&o.stderr));
    // a folder named so is used, and recorded lossily in the summary
    let d = dir("not-utf8");
    let o = Command::new(env!("CARGO_BIN_EXE_sorter"))
        .args([
            "experiment",
            "exp1",
            "--seeds",
            "1",
            "--episodes",
            "2",
            "--out",
        ])
        .arg(odd)
        .current_dir(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o.stderr));
    let summary = std::fs::read_dir(&d)
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let summary = std::fs::read_to_string(summary.join("exp1/summary.md")).unwrap();
    assert!(summary.contains("--out o\u{fffd}"), "{summary}");
    std::fs::remove_dir_all(&d).unwrap();
}

//! The command line: infer, learnwts, learnstruct, and bad flags.

use sorter::mln::{Mln, cli};
use std::path::PathBuf;

fn data(f: &str) -> String {
    format!("{}/tests/data/mln/{f}", env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sorter-mln-cli-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn run(args: &[&str]) -> Result<String, sorter::mln::MlnError> {
    cli::run(&args.iter().map(|s| s.to_string()).collect::<Vec<_>>())
}

#[test]
fn infer_exact_writes_result_lines() {
    let out = tmp("smokers.result");
    let o = out.to_str().unwrap();
    let msg = run(&[
        "infer",
        "-i",
        &data("smokers.mln"),
        "-e",
        &data("smokers.db"),
        "-r",
        o,
        "-q",
        "Smokes,Cancer",
        "--exact",
    ])
    .unwrap();
    assert!(msg.contains("exact"), "{msg}");
    let text = std::fs::read_to_string(&out).unwrap();
    assert_eq!(text.lines().count(), 8);
    // Cancer(Anna) = sigmoid(1.5)
    assert!(text.contains("Cancer(Anna) 0.8176\n"), "{text}");
    assert!(text.contains("Smokes(Anna) 1.0000\n"), "{text}");
    // MC-SAT with a seed is reproducible
    let run_ms = || {
        run(&[
            "infer",
            "-i",
            &data("smokers.mln"),
            "-e",
            &data("smokers.db"),
            "-r",
            o,
            "-q",
            "Smokes",
            "-ms",
            "--seed",
            "9",
        ])
        .unwrap();
        std::fs::read_to_string(&out).unwrap()
    };
    assert_eq!(run_ms(), run_ms());
    run(&[
        "infer",
        "-i",
        &data("smokers.mln"),
        "-e",
        &data("smokers.db"),
        "-r",
        o,
        "-q",
        "Smokes,Cancer",
        "-m",
    ])
    .unwrap();
    assert!(
        std::fs::read_to_string(&out)
            .unwrap()
            .contains("Smokes(Bob) 1\n")
    );
}

#[test]
fn learnwts_then_infer() {
    let out = tmp("goto-learned.mln");
    let o = out.to_str().unwrap();
    let dbs = format!(
        "{},{},{}",
        data("goto1.db"),
        data("goto2.db"),
        data("goto3.db")
    );
    run(&[
        "learnwts",
        "-i",
        &data("goto.mln"),
        "-t",
        &dbs,
        "-o",
        o,
        "-ne",
        "Goto",
        "-d",
    ])
    .unwrap();
    let m = Mln::parse(&std::fs::read_to_string(&out).unwrap(), o).unwrap();
    assert!(m.formulas()[0].weight().unwrap() > 1.0);
    assert!(m.formulas()[1].is_hard());
    let res = tmp("goto.result");
    let r = res.to_str().unwrap();
    run(&[
        "infer",
        "-i",
        o,
        "-e",
        &data("goto_query.db"),
        "-r",
        r,
        "-q",
        "Goto",
        "--exact",
    ])
    .unwrap();
    let text = std::fs::read_to_string(&res).unwrap();
    let p = |a: &str| -> f64 {
        text.lines()
            .find(|l| l.starts_with(a))
            .unwrap()
            .split(' ')
            .nth(1)
            .unwrap()
            .parse()
            .unwrap()
    };
    assert!(p("Goto(B2)") > 0.7, "{text}");
    assert_eq!(p("Goto(O1)"), 0.0, "hard formula: only baskets");
    // generative
    run(&[
        "learnwts",
        "-i",
        &data("goto.mln"),
        "-t",
        &dbs,
        "-o",
        o,
        "-ne",
        "Goto",
        "-g",
        "--prior-sd",
        "10",
    ])
    .unwrap();
}

#[test]
fn learnstruct_runs() {
    let out = tmp("goto-struct.mln");
    let o = out.to_str().unwrap();
    let dbs = format!(
        "{},{},{}",
        data("goto1.db"),
        data("goto2.db"),
        data("goto3.db")
    );
    let m = Mln::parse("Goto(thing!)\nCarrying(thing)\nColor(thing, color)\nisBasket(thing)\nisBasket(a) v !Goto(a).\n", "x.mln").unwrap();
    let input = tmp("struct-in.mln");
    std::fs::write(&input, m.to_alchemy()).unwrap();
    let msg = run(&[
        "learnstruct",
        "-i",
        input.to_str().unwrap(),
        "-t",
        &dbs,
        "-o",
        o,
        "-ne",
        "Goto",
        "--penalty",
        "0.1",
        "--beam",
        "3",
    ])
    .unwrap();
    assert!(msg.starts_with("learned"), "{msg}");
    assert!(Mln::parse(&std::fs::read_to_string(&out).unwrap(), o).is_ok());
}

#[test]
fn bad_flags_are_one_line_errors() {
    for args in [
        vec!["infer", "-x"],
        vec!["frobnicate"],
        vec!["infer", "-i"],
        vec![
            "learnwts", "-i", "nope.mln", "-t", "a.db", "-o", "o.mln", "-ne", "P",
        ],
        vec![
            "infer",
            "-i",
            &data("smokers.mln"),
            "-r",
            "/tmp/x",
            "-q",
            "Nope",
            "--exact",
        ],
        vec![
            "infer",
            "-i",
            &data("smokers.mln"),
            "-r",
            "/tmp/x",
            "-q",
            "Smokes",
            "--exact",
            "-ms",
        ],
        vec![
            "learnwts",
            "-i",
            &data("goto.mln"),
            "-t",
            &data("goto1.db"),
            "-o",
            "/tmp/x",
            "-ne",
            "Goto",
            "--prior-sd",
            "abc",
        ],
    ] {
        let e = run(&args).unwrap_err().to_string();
        assert!(!e.contains('\n') && !e.is_empty(), "{args:?}: {e}");
    }
    let bad = tmp("bad.mln");
    std::fs::write(&bad, "P(t)\n1 P(x) ^\n").unwrap();
    let e = run(&[
        "infer",
        "-i",
        bad.to_str().unwrap(),
        "-r",
        "/tmp/x",
        "-q",
        "P",
    ])
    .unwrap_err()
    .to_string();
    assert!(
        e.ends_with("bad.mln:2:9: expected an atom, '!' or '(', found end of line"),
        "{e}"
    );
}

//! `sorter mln infer | learnwts | learnstruct`: through the library's entry point
//! (`mln::cli::run`) and through the real binary in a temporary directory, outputs checked
//! against known answers, bad flags and bad input one line on stderr, a non-zero exit and
//! no panic.

use crate::common;

/// Through `mln::cli::run`, as `main` calls it.
mod library {

    use super::common::file as tmp;
    use sorter::mln::{Mln, cli};

    fn data(f: &str) -> String {
        format!("{}/tests/data/mln/{f}", env!("CARGO_MANIFEST_DIR"))
    }

    /// The three goto training databases, as `-t` takes them.
    fn goto_dbs() -> String {
        ["goto1.db", "goto2.db", "goto3.db"].map(data).join(",")
    }

    fn run(args: &[&str]) -> Result<String, sorter::mln::MlnError> {
        cli::run(&args.iter().map(|s| s.to_string()).collect::<Vec<_>>()).map(|o| o.summary)
    }

    #[test]
    fn infer_exact_writes_result_lines() {
        let out = tmp("smokers.result");
        let o = out.to_str().unwrap();
        // infer on the smokers, with the query and the algorithm's flags
        let (mln, db) = (data("smokers.mln"), data("smokers.db"));
        let infer = |rest: &[&str]| {
            let args = ["infer", "-i", &mln, "-e", &db, "-r", o, "-q"];
            run(&[&args[..], rest].concat()).unwrap()
        };
        let msg = infer(&["Smokes,Cancer", "--exact"]);
        assert!(msg.contains("exact"), "{msg}");
        let text = std::fs::read_to_string(&out).unwrap();
        assert_eq!(text.lines().count(), 8);
        // Cancer(Anna) = sigmoid(1.5)
        assert!(text.contains("Cancer(Anna) 0.8176\n"), "{text}");
        assert!(text.contains("Smokes(Anna) 1.0000\n"), "{text}");
        // MC-SAT with a seed is reproducible
        let run_ms = || {
            infer(&["Smokes", "-ms", "--seed", "9"]);
            std::fs::read_to_string(&out).unwrap()
        };
        assert_eq!(run_ms(), run_ms());
        infer(&["Smokes,Cancer", "-m"]);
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
        let dbs = goto_dbs();
        let learnwts = |extra: &[&str]| {
            let args = [
                "learnwts",
                "-i",
                &data("goto.mln"),
                "-t",
                &dbs,
                "-o",
                o,
                "-ne",
                "Goto",
            ];
            run(&[&args[..], extra].concat()).unwrap();
        };
        learnwts(&["-d"]);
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
        learnwts(&["-g", "--prior-sd", "10"]);
    }

    #[test]
    fn learnstruct_runs() {
        let out = tmp("goto-struct.mln");
        let o = out.to_str().unwrap();
        let dbs = goto_dbs();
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
    fn a_verb_s_help_is_its_usage_line() {
        for verb in ["infer", "learnwts", "learnstruct"] {
            let line = run(&[verb, "--help"]).unwrap();
            assert!(
                line.starts_with(&format!("sorter mln {verb} -i ")),
                "{line}"
            );
            assert_eq!(line.lines().count(), 1);
        }
    }

    #[test]
    fn bad_flags_are_one_line_errors() {
        let smokers = data("smokers.mln");
        let infer_smokers = |query: &[&'static str]| {
            [&["infer", "-i", &smokers, "-r", "/tmp/x", "-q"], query].concat()
        };
        for args in [
            vec!["infer", "-x"],
            vec!["frobnicate"],
            vec!["infer", "-i"],
            vec![
                "learnwts", "-i", "nope.mln", "-t", "a.db", "-o", "o.mln", "-ne", "P",
            ],
            infer_smokers(&["Nope", "--exact"]),
            infer_smokers(&["Smokes", "--exact", "-ms"]),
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
}

/// Through the real binary.
mod binary {

    use super::common::{dir, file_in, text};
    use sorter::mln::{Formula, Mln};
    use std::path::{Path, PathBuf};

    /// A fresh folder `name` holding `files` (file name, text): the folder and the files' paths.
    fn fixture<const N: usize>(name: &str, files: [(&str, &str); N]) -> (PathBuf, [String; N]) {
        let d = dir(name);
        let paths = files.map(|(file, text)| file_in(&d, file, text));
        (d, paths)
    }

    struct Out {
        ok: bool,
        code: Option<i32>,
        stdout: String,
        stderr: String,
    }

    fn sorter(args: &[&str]) -> Out {
        let o = super::common::sorter(args);
        Out {
            ok: o.status.success(),
            code: o.status.code(),
            stdout: text(&o.stdout),
            stderr: text(&o.stderr),
        }
    }

    /// `sorter mln CMD -i MLN -t DBS -o OUT -ne QUERY`, to which a test may add flags.
    fn learn<'a>(
        cmd: &'a str,
        mln: &'a str,
        dbs: &'a str,
        out: &'a str,
        query: &'a str,
    ) -> [&'a str; 10] {
        ["mln", cmd, "-i", mln, "-t", dbs, "-o", out, "-ne", query]
    }

    /// Runs and expects success; returns stdout.
    fn ok(args: &[&str]) -> String {
        let o = sorter(args);
        assert!(o.ok, "{args:?} failed: {}", o.stderr);
        assert!(
            o.stderr.is_empty(),
            "{args:?} wrote to stderr: {}",
            o.stderr
        );
        o.stdout
    }

    /// Runs and expects failure: non-zero exit, exactly one line on stderr, no panic. Returns it.
    fn fails(args: &[&str]) -> String {
        let o = sorter(args);
        assert!(!o.ok, "{args:?} succeeded: {}", o.stdout);
        assert_ne!(o.code, Some(0));
        assert!(
            !o.stderr.contains("panicked"),
            "{args:?} panicked: {}",
            o.stderr
        );
        assert_eq!(
            o.stderr.lines().count(),
            1,
            "{args:?}: not one line:\n{}",
            o.stderr
        );
        assert!(o.stderr.ends_with('\n'));
        o.stderr.trim_end().to_string()
    }

    fn marginal(result: &str, atom: &str) -> f64 {
        let line = result
            .lines()
            .find(|l| l.split(' ').next() == Some(atom))
            .unwrap_or_else(|| panic!("no {atom} in\n{result}"));
        line.split(' ').nth(1).unwrap().parse().unwrap()
    }

    const SMOKE: &str = "Smokes(person)\nCancer(person)\n1.5 Smokes(x) => Cancer(x)\n";
    /// sigmoid(1.5): Cancer(Anna) true satisfies the only grounding left (weight e^1.5).
    const SIGMOID_1_5: f64 = 0.817_574_476_193_643_6;

    #[test]
    fn infer_exact_mcsat_and_map() {
        let (d, [mln, db]) = fixture("infer", [("s.mln", SMOKE), ("s.db", "Smokes(Anna)\n")]);
        let out = d.join("out").to_str().unwrap().to_string();
        let base = [
            "mln", "infer", "-i", &mln, "-e", &db, "-r", &out, "-q", "Cancer",
        ];

        let say = ok(&[&base[..], &["--exact"]].concat());
        assert_eq!(say, format!("1 marginals (exact) written to {out}\n"));
        assert_eq!(
            std::fs::read_to_string(&out).unwrap(),
            "Cancer(Anna) 0.8176\n"
        );

        // MC-SAT with the default options: within 0.02 of exact for every seed tried
        for seed in ["1", "2", "3", "4", "5"] {
            let say = ok(&[&base[..], &["-ms", "--seed", seed]].concat());
            assert!(say.contains("(MC-SAT)"), "{say}");
            let text = std::fs::read_to_string(&out).unwrap();
            let p = marginal(&text, "Cancer(Anna)");
            assert!((p - SIGMOID_1_5).abs() < 0.02, "seed {seed}: {p}");
        }
        // same seed, same file; MC-SAT is also the default when no method is named
        ok(&[&base[..], &["-ms", "--seed", "7"]].concat());
        let a = std::fs::read_to_string(&out).unwrap();
        ok(&[&base[..], &["--seed", "7"]].concat());
        assert_eq!(a, std::fs::read_to_string(&out).unwrap());
        // Alchemy's names for the sample counts
        ok(&[
            &base[..],
            &["-ms", "-maxSteps", "200", "-burnMaxSteps", "10"],
        ]
        .concat());

        // MAP: Cancer(Anna) true (cost 0)
        let say = ok(&[&base[..], &["-m"]].concat());
        assert!(say.contains("cost 0.0000"), "{say}");
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "Cancer(Anna) 1\n");
    }

    #[test]
    fn infer_textbook_smokers() {
        let d = dir("smokers");
        let data = |f: &str| format!("{}/tests/data/mln/{f}", env!("CARGO_MANIFEST_DIR"));
        let out = d.join("smokers.result").to_str().unwrap().to_string();
        let (mln, db) = (data("smokers.mln"), data("smokers.db"));
        let base = [
            "mln",
            "infer",
            "-i",
            &mln,
            "-e",
            &db,
            "-r",
            &out,
            "-q",
            "Smokes,Cancer",
        ];
        ok(&[&base[..], &["--exact"]].concat());
        let exact = std::fs::read_to_string(&out).unwrap();
        assert_eq!(exact.lines().count(), 8);
        // Daniel has no friends: P(Smokes) = (1 + e^1.5) / (3 e^1.5 + 1)
        let e = 1.5f64.exp();
        assert!((marginal(&exact, "Smokes(Daniel)") - (1.0 + e) / (3.0 * e + 1.0)).abs() < 5e-5);
        ok(&[&base[..], &["-ms", "--samples", "20000"]].concat());
        let sampled = std::fs::read_to_string(&out).unwrap();
        for line in exact.lines() {
            let atom = line.split(' ').next().unwrap();
            let (x, y) = (marginal(&exact, atom), marginal(&sampled, atom));
            assert!((x - y).abs() < 0.02, "{atom}: exact {x} MC-SAT {y}");
        }
        // too many worlds for the given limit: refused, naming MC-SAT
        let e = fails(&[&base[..], &["--exact", "--max-worlds", "10"]].concat());
        assert!(e.contains("use MC-SAT (-ms)"), "{e}");
    }

    #[test]
    fn learnwts_writes_parsable_mln_with_known_weights() {
        // one formula over 10 constants, 7 true in each of two databases: with a flat prior
        // the weight is the log-odds ln(7/3) of the empirical frequency 0.7
        let (d, [mln, a1, a2]) = fixture(
            "learnwts",
            [
                (
                    "a.mln",
                    "t = {C0, C1, C2, C3, C4, C5, C6, C7, C8, C9}\nA(t)\nB(t)\n0 A(x)\nB(x) => A(x).\n",
                ),
                ("a1.db", "A(C0)\nA(C1)\nA(C2)\nA(C3)\nA(C4)\nA(C5)\nA(C6)\n"),
                ("a2.db", "A(C3)\nA(C4)\nA(C5)\nA(C6)\nA(C7)\nA(C8)\nA(C9)\n"),
            ],
        );
        let out = d.join("learned.mln").to_str().unwrap().to_string();
        let dbs = format!("{a1},{a2}");
        for method in ["-d", "-g"] {
            let say = ok(&[
                &learn("learnwts", &mln, &dbs, &out, "A")[..],
                &[method, "--prior-sd", "1000"],
            ]
            .concat());
            assert!(say.contains("from 2 databases"), "{say}");
            let text = std::fs::read_to_string(&out).unwrap();
            let m = Mln::parse(&text, &out).unwrap_or_else(|e| panic!("{e}\n{text}"));
            let w = m.formulas()[0].weight().unwrap();
            assert!((w - (7.0f64 / 3.0).ln()).abs() < 1e-3, "{method}: {w}");
            assert!(m.formulas()[1].is_hard());
        }
        // the default prior (sd 2, discriminative) pulls the weight towards 0: the optimum of
        // 14 w - 20 ln(1 + e^w) - w^2 / 8 solves 14 - 20 sigmoid(w) - w / 4 = 0 (w = 0.8001)
        ok(&[
            "mln", "learnwts", "-i", &mln, "-t", &dbs, "-o", &out, "-ne", "A",
        ]);
        let m = Mln::parse(&std::fs::read_to_string(&out).unwrap(), &out).unwrap();
        let w = m.formulas()[0].weight().unwrap();
        let (mut lo, mut hi) = (0.0f64, 2.0f64);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if 14.0 - 20.0 / (1.0 + (-mid).exp()) - mid / 4.0 > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        assert!((w - lo).abs() < 1e-4, "learned {w}, optimum {lo}");
    }

    #[test]
    fn learnstruct_finds_planted_clause() {
        // five databases of six things: exactly one thing has both P and R, and Goto is that
        // thing; the others have P or R or neither (a fixed pattern, no randomness)
        let d = dir("learnstruct");
        let mln = file_in(&d, "p.mln", "Goto(thing!)\nP(thing)\nR(thing)\nS(thing)\n");
        let mut dbs = Vec::new();
        for k in 0..5 {
            let mut text = String::new();
            for i in 0..6 {
                let star = i == k;
                let (p, r) = if star {
                    (true, true)
                } else {
                    ((i + k) % 3 == 0, (i + k) % 3 == 1)
                };
                for (pred, t) in [("P", p), ("R", r), ("S", (i * 7 + k) % 2 == 0)] {
                    text.push_str(&format!("{}{pred}(T{i})\n", if t { "" } else { "!" }));
                }
                if star {
                    text.push_str(&format!("Goto(T{i})\n"));
                }
            }
            dbs.push(file_in(&d, &format!("p{k}.db"), &text));
        }
        let out = d.join("learned.mln").to_str().unwrap().to_string();
        let say = ok(&[
            &learn("learnstruct", &mln, &dbs.join(","), &out, "Goto")[..],
            &["--penalty", "0.01", "--max-literals", "3", "--beam", "5"],
        ]
        .concat());
        assert!(say.contains("from 5 databases"), "{say}");
        let text = std::fs::read_to_string(&out).unwrap();
        let m = Mln::parse(&text, &out).unwrap_or_else(|e| panic!("{e}\n{text}"));
        let lits = |f: &Formula| -> Vec<String> {
            let mut v: Vec<String> = match f {
                Formula::Or(xs) => xs.iter().map(|x| x.to_string()).collect(),
                x => vec![x.to_string()],
            };
            v.sort();
            v
        };
        assert!(
            m.formulas()
                .iter()
                .any(|f| lits(&f.formula) == ["!P(a)", "!R(a)", "Goto(a)"]
                    && f.weight().unwrap() > 1.0),
            "planted clause missing:\n{text}"
        );
    }

    #[test]
    fn bad_input_is_one_line_and_non_zero() {
        let (d, [good, db, bad, bad_db]) = fixture(
            "bad",
            [
                ("s.mln", SMOKE),
                ("s.db", "Smokes(Anna)\n"),
                ("bad.mln", "Smokes(person)\n1 Smokes(x) ^\n"),
                ("bad.db", "Smokes(Anna)\nCancer(Anna, Bob)\n"),
            ],
        );
        let out = d.join("out").to_str().unwrap().to_string();
        let missing = d.join("nope.mln").to_str().unwrap().to_string();

        // a missing file names the file
        let e = fails(&["mln", "infer", "-i", &missing, "-r", &out, "-q", "Cancer"]);
        assert!(e.starts_with("sorter: ") && e.contains("nope.mln"), "{e}");
        // a syntax error: file:line:col and what was expected
        let e = fails(&["mln", "infer", "-i", &bad, "-r", &out, "-q", "Smokes"]);
        assert_eq!(
            e,
            format!("sorter: {bad}:2:14: expected an atom, '!' or '(', found end of line")
        );
        // an error in the evidence file
        let e = fails(&[
            "mln", "infer", "-i", &good, "-e", &bad_db, "-r", &out, "-q", "Cancer",
        ]);
        assert_eq!(
            e,
            format!("sorter: {bad_db}:2:1: expected 1 argument(s) for 'Cancer', found 2")
        );
        // an unknown flag, a missing value, an unknown command, nothing at all
        let e = fails(&["mln", "infer", "-i", &good, "--frobnicate"]);
        assert!(e.contains("found '--frobnicate'"), "{e}");
        let e = fails(&["mln", "infer", "-i"]);
        assert!(e.contains("expected a value after -i"), "{e}");
        let e = fails(&["mln", "frobnicate"]);
        assert!(e.contains("expected infer, learnwts or learnstruct"), "{e}");
        fails(&["mln"]);
        // a query predicate that is not declared, two methods at once, a bad number
        let base = ["mln", "infer", "-i", &good, "-e", &db, "-r", &out];
        let e = fails(&[&base[..], &["-q", "Nope"]].concat());
        assert!(e.contains("'Nope'"), "{e}");
        fails(&[&base[..], &["-q", "Cancer", "--exact", "-ms"]].concat());
        let e = fails(&[&base[..], &["-q", "Cancer", "--samples", "many"]].concat());
        assert!(e.contains("'many'"), "{e}");
        fails(&[&base[..], &["-q", "Cancer", "--samples", "0"]].concat());
        // learning: a missing training file, a bad prior
        let nodb = d.join("none.db").to_str().unwrap().to_string();
        let lw = ["mln", "learnwts", "-i", &good, "-o", &out, "-ne", "Cancer"];
        let e = fails(&[&lw[..], &["-t", &nodb]].concat());
        assert!(e.contains("none.db"), "{e}");
        fails(&[&lw[..], &["-t", &db, "--prior-sd", "-1"]].concat());
        fails(&[&lw[..], &["-t", &db, "-d", "-g"]].concat());
        fails(
            &[
                &learn("learnstruct", &good, &db, &out, "Cancer")[..],
                &["--beam", "x"],
            ]
            .concat(),
        );
        // nothing was written by the failed runs
        assert!(!Path::new(&out).exists());
        // help is not an error
        let help = ok(&["mln", "help"]);
        assert!(help.contains("sorter mln learnstruct"), "{help}");
    }

    #[test]
    fn map_with_a_one_atom_block() {
        // evidence rules out Goto(A) and Goto(B): the block has one possible atom, and the
        // formula that wants it false is violated whatever MaxWalkSAT does (it used to panic
        // drawing a random other value for that block)
        let (d, [mln, db]) = fixture(
            "map1",
            [
                ("g.mln", "thing = {A, B, C}\nGoto(thing!)\n2 !Goto(x)\n"),
                ("g.db", "!Goto(A)\n!Goto(B)\n"),
            ],
        );
        let out = d.join("out").to_str().unwrap().to_string();
        let say = ok(&[
            "mln", "infer", "-i", &mln, "-e", &db, "-r", &out, "-q", "Goto", "-m",
        ]);
        assert!(say.contains("cost 2.0000"), "{say}");
        assert_eq!(
            std::fs::read_to_string(&out).unwrap(),
            "Goto(A) 0\nGoto(B) 0\nGoto(C) 1\n"
        );
        ok(&[
            "mln", "infer", "-i", &mln, "-e", &db, "-r", &out, "-q", "Goto", "--exact",
        ]);
        assert_eq!(
            std::fs::read_to_string(&out).unwrap(),
            "Goto(A) 0.0000\nGoto(B) 0.0000\nGoto(C) 1.0000\n"
        );
    }

    #[test]
    fn a_training_database_that_breaks_a_hard_formula_is_named_by_its_file() {
        let (d, [mln, good, bad]) = fixture(
            "named-db",
            [
                (
                    "g.mln",
                    "Goto(thing!)\nisBasket(thing)\n0 Goto(a) v !isBasket(a)\nisBasket(a) v !Goto(a).\n",
                ),
                ("good.db", "isBasket(B1)\nGoto(B1)\n"),
                ("bad.db", "isBasket(B1)\nGoto(O1)\n"),
            ],
        );
        let out = d.join("out.mln");
        let out = out.to_str().unwrap();
        let dbs = format!("{good},{bad}");
        for cmd in ["learnwts", "learnstruct"] {
            let err = fails(&learn(cmd, &mln, &dbs, out, "Goto"));
            assert!(err.contains("bad.db"), "{cmd}: {err}");
            assert!(!err.contains("good.db"), "{cmd}: {err}");
        }
        assert!(!Path::new(out).exists(), "nothing written");
    }

    /// The count `N` in `after N of` of a line that says where a run stopped.
    fn done_of(line: &str) -> usize {
        let rest = line.split(" after ").nth(1).unwrap();
        rest.split(' ').next().unwrap().parse().unwrap()
    }

    /// MC-SAT under `--max-seconds` stops where the budget runs out: past its burn-in it
    /// writes the marginals of the samples drawn and says how many on stderr; in its
    /// burn-in it has nothing to write, and fails with one line.
    #[test]
    fn mcsat_stops_at_its_time_budget_and_says_where() {
        let d = dir("budget-mcsat");
        let out = d.join("out");
        let out = out.to_str().unwrap();
        let (mln, db) = ("tests/data/mln/smokers.mln", "tests/data/mln/smokers.db");
        let mut infer: Vec<&str> = "mln infer -q Smokes,Cancer -i".split(' ').collect();
        infer.extend([mln, "-e", db, "-r", out]);
        let o = sorter(
            &[
                &infer[..],
                &["--samples", "1000000000", "--burn-in", "10"],
                &["--max-seconds", "0.3"],
            ]
            .concat(),
        );
        assert!(o.ok, "{}", o.stderr);
        assert_eq!(o.stdout, format!("8 marginals (MC-SAT) written to {out}\n"));
        assert_eq!(o.stderr.lines().count(), 1, "{}", o.stderr);
        let line = o.stderr.trim_end();
        assert!(
            line.starts_with("sorter: MC-SAT stopped at its time budget of 0.3 s after "),
            "{line}"
        );
        assert!(line.ends_with(" of 1000000000 samples (after the burn-in); the marginals written are those of the samples drawn"), "{line}");
        let n = done_of(line);
        assert!(n > 0 && n < 1_000_000_000, "{line}");
        let result = std::fs::read_to_string(out).unwrap();
        assert_eq!(marginal(&result, "Smokes(Anna)"), 1.0);
        assert!((0.0..=1.0).contains(&marginal(&result, "Cancer(Bob)")));
        std::fs::remove_file(out).unwrap();
        // a microsecond is over before the first sample: nothing is written
        let err = fails(&[&infer[..], &["--max-seconds", "0.000001"]].concat());
        assert_eq!(
            err,
            "sorter: MC-SAT stopped at its time budget of 0.000001 s after 0 of 10000 samples (in the burn-in, after 0 of its 1000), with nothing to write; raise --max-seconds"
        );
        assert!(!Path::new(out).exists());
        // only MC-SAT takes a budget, and only a positive one
        for (extra, needle) in [
            (["--exact", "--max-seconds", "1"], "only with MC-SAT"),
            (["-m", "--max-seconds", "1"], "only with MC-SAT"),
            (["-ms", "--max-seconds", "0"], "positive number of seconds"),
            (
                ["-ms", "--max-seconds", "inf"],
                "positive number of seconds",
            ),
            (["-ms", "--max-seconds", "-2"], "positive number of seconds"),
        ] {
            let err = fails(&[&infer[..], &extra[..]].concat());
            assert!(err.contains(needle), "{extra:?}: {err}");
        }
        std::fs::remove_dir_all(&d).unwrap();
    }

    /// The learners under `--max-seconds`: weight learning writes the weights of the last
    /// iteration done and says how many; stopped before the first it fails; structure
    /// learning keeps the rounds done (none, for a microsecond).
    #[test]
    fn learners_stop_at_their_time_budget_and_say_where() {
        // a ring of 500 linked atoms: one component of 2^500 worlds, so the expectations
        // come from MC-SAT at every iteration (at most 50, some 15 s on an idle 2-core
        // machine for three copies: far over the budget, and a first iteration well in it)
        let n = 500;
        let people: Vec<String> = (1..=n).map(|i| format!("P{i}")).collect();
        let mln = format!(
            "p = {{{}}}\nQ(p)\nL(p,p)\n1 L(x,y) => (Q(x) <=> Q(y))\n",
            people.join(",")
        );
        let db: String = (1..=n)
            .map(|i| {
                format!(
                    "L(P{i},P{})\n{}Q(P{i})\n",
                    i % n + 1,
                    if i % 3 == 0 { "!" } else { "" }
                )
            })
            .collect();
        let (d, [mln, db]) = fixture(
            "budget-learn",
            [("ring.mln", mln.as_str()), ("ring.db", db.as_str())],
        );
        let out = d.join("out.mln");
        let out = out.to_str().unwrap();
        let dbs = format!("{db},{db},{db}");
        let o = sorter(
            &[
                &learn("learnwts", &mln, &dbs, out, "Q")[..],
                &["--max-seconds", "2", "--max-ground-clauses", "2000000"],
            ]
            .concat(),
        );
        assert!(o.ok, "{}", o.stderr);
        let line = o.stderr.trim_end();
        assert_eq!(o.stderr.lines().count(), 1, "{}", o.stderr);
        assert!(
            line.starts_with("sorter: weight learning stopped at its time budget of 2 s after "),
            "{line}"
        );
        assert!(line.ends_with(" of at most 50 iterations; the weights written are those of the last iteration done"), "{line}");
        let done = done_of(line);
        assert!(done > 0 && done < 50, "{line}");
        let learned = Mln::parse(&std::fs::read_to_string(out).unwrap(), out).unwrap();
        assert!(learned.formulas()[0].weight.is_some_and(f64::is_finite));
        std::fs::remove_file(out).unwrap();
        let err = fails(
            &[
                &learn("learnwts", &mln, &dbs, out, "Q")[..],
                &[
                    "--max-seconds",
                    "0.000001",
                    "--max-ground-clauses",
                    "2000000",
                ],
            ]
            .concat(),
        );
        assert_eq!(
            err,
            "sorter: weight learning stopped at its time budget of 0.000001 s after 0 of at most 50 iterations, with nothing to write; raise --max-seconds"
        );
        assert!(!Path::new(out).exists());
        // structure learning stopped in its first round writes the given formulas
        let goto = |f: &str| format!("tests/data/mln/{f}");
        let dbs = ["goto1.db", "goto2.db", "goto3.db"].map(goto).join(",");
        let decls = goto("goto-decls.mln");
        let o = sorter(
            &[
                &learn("learnstruct", &decls, &dbs, out, "Goto")[..],
                &["--max-seconds", "0.000001"],
            ]
            .concat(),
        );
        assert!(o.ok, "{}", o.stderr);
        assert_eq!(
            o.stderr,
            "sorter: structure learning stopped at its time budget of 0.000001 s after 0 of at most 10 rounds (0 clauses added; round 1 stopped after 0 candidates); the clauses written are those of the rounds done\n"
        );
        let given = Mln::parse(&std::fs::read_to_string(&decls).unwrap(), &decls).unwrap();
        let written = Mln::parse(&std::fs::read_to_string(out).unwrap(), out).unwrap();
        assert_eq!(written, given);
        std::fs::remove_dir_all(&d).unwrap();
    }
}

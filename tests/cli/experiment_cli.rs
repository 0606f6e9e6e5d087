//! `sorter experiment` through the real binary: every experiment's folder, and the same
//! files byte for byte whatever the number of parallel jobs.

use crate::common;
use common::{dir as out_dir, sorter};
use sorter::experiment::Experiment;
use std::path::{Path, PathBuf};

fn experiment(name: &str, seeds: &str, episodes: &str, jobs: &str, out: &Path) -> String {
    let o = sorter(&[
        "experiment",
        name,
        "--seeds",
        seeds,
        "--episodes",
        episodes,
        "--jobs",
        jobs,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap()
}

/// Every file below `dir`, by relative path, with its bytes.
fn files(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((
                    p.strip_prefix(dir).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                ));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn experiment_output_does_not_depend_on_jobs() {
    let (a, b) = (out_dir("one"), out_dir("two"));
    experiment("exp1", "2", "10", "1", &a);
    experiment("exp1", "2", "10", "2", &b);
    let (fa, fb) = (files(&a), files(&b));
    let names: Vec<_> = fa.iter().map(|f| f.0.display().to_string()).collect();
    assert_eq!(
        names,
        [
            "exp1/curves.csv",
            "exp1/return.svg",
            "exp1/runs.csv",
            "exp1/runs.toml",
            "exp1/steps.svg",
            "exp1/summary.md"
        ]
    );
    for svg in [&fa[1].1, &fa[4].1] {
        a_mean_line_per_agent(&String::from_utf8(svg.clone()).unwrap());
    }
    // the summaries record the command, whose --out differs
    let (sa, sb) = (a.display().to_string(), b.display().to_string());
    let same_out = |bytes: &[u8]| String::from_utf8_lossy(bytes).replace(&sb, &sa);
    for ((pa, da), (pb, db)) in fa.iter().zip(&fb) {
        assert_eq!(pa, pb);
        assert!(
            same_out(da) == same_out(db),
            "{} differs between --jobs 1 and --jobs 2",
            pa.display()
        );
    }
    exp1_summary_of_two_seeds(&String::from_utf8(fa[5].1.clone()).unwrap(), &a);
    // train rows and test rows of every arm and seed
    let csv = String::from_utf8(fa[2].1.clone()).unwrap();
    assert_eq!(csv.lines().count(), 1 + 2 * 2 * (6 + 10));
    assert!(
        csv.lines()
            .nth(1)
            .unwrap()
            .starts_with("1,1,IF,critic,oracle,6,classic,train,")
    );
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

/// The binary run in the folder `at`.
fn sorter_in(at: &Path, args: &[&str]) -> std::process::Output {
    common::command(args).current_dir(at).output().unwrap()
}

#[test]
fn seed_ranges_merged_are_the_single_run_byte_for_byte() {
    // confidence's labels hold commas, exp1's runs are blocks of one start each
    let root = out_dir("merge");
    let whole = root.join("whole");
    std::fs::create_dir_all(&whole).unwrap();
    let run = |at: &Path, seeds: &str, out: &str| {
        let o = sorter_in(
            at,
            &[
                "experiment",
                "confidence",
                "--seeds",
                seeds,
                "--episodes",
                "10",
                "--out",
                out,
            ],
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run(&whole, "3", "m");
    run(&root, "2..3", "a");
    run(&root, "1", "b");
    let merge = |args: &[&str]| sorter_in(&root, &[&["experiment", "merge"], args].concat());
    let o = merge(&["a", "b", "--out", "m"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(files(&whole.join("m")), files(&root.join("m")));
    let summary = std::fs::read_to_string(root.join("m/confidence/summary.md")).unwrap();
    assert!(summary.contains("`sorter experiment confidence --seeds 3 --episodes 10 --out m`"));
    // a seed in two parts, another command, a folder with no runs: one line each
    let refused = |args: &[&str], says: &str| {
        let o = merge(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(says), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
    };
    refused(&["a", "a"], "a/confidence: seed 2 is also in a/confidence");
    run(&root, "4", "c");
    refused(&["a", "c"], "c/confidence: seed 2 is also in a/confidence");
    let o = sorter_in(
        &root,
        &[
            "experiment",
            "confidence",
            "--seeds",
            "4..4",
            "--episodes",
            "11",
            "--out",
            "d",
        ],
    );
    assert!(o.status.success());
    refused(
        &["a", "d"],
        "expected the command of a/confidence with other seeds",
    );
    refused(
        &["nowhere", "a"],
        "nowhere: expected the --out folder of an experiment",
    );
    refused(
        &["a", "nowhere"],
        "nowhere/confidence/runs.toml: cannot read",
    );
    std::fs::remove_file(root.join("b/confidence/runs.csv")).unwrap();
    refused(&["a", "b"], "b/confidence/runs.csv: cannot read");
    let _ = std::fs::remove_dir_all(&root);
}

/// exp1's figure `svg` is XML with one mean line of 10 points per agent (IF, SMDP Q) and
/// the colour changes marked.
fn a_mean_line_per_agent(svg: &str) {
    let palette =
        sorter::experiment::PALETTE.map(|c| format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2));
    let doc = roxmltree::Document::parse(svg).unwrap();
    let lines: Vec<(String, usize)> = doc
        .descendants()
        .filter(|n| n.has_tag_name("polyline"))
        .map(|n| {
            let points = n
                .attribute("points")
                .unwrap_or("")
                .split_whitespace()
                .count();
            (n.attribute("stroke").unwrap_or("").to_string(), points)
        })
        .collect();
    for colour in &palette[..2] {
        let of: Vec<usize> = lines
            .iter()
            .filter(|l| l.0.eq_ignore_ascii_case(colour))
            .map(|l| l.1)
            .collect();
        assert_eq!(of, [10], "{colour}: {lines:?}");
    }
    assert!(svg.contains("colour change"));
}

/// exp1's summary over 2 seeds of 10 episodes, written to `out`: the command as given
/// (without --jobs), the settings, the arms and the optimum, then five blocks each.
fn exp1_summary_of_two_seeds(summary: &str, out: &Path) {
    assert!(
        summary.contains(&format!(
            "`sorter experiment exp1 --seeds 2 --episodes 10 --out {}`",
            out.display()
        )),
        "{summary}"
    );
    assert!(summary.contains("- seeds: 2 (1..=2)"), "{summary}");
    assert!(summary.contains("blocks:2"), "{summary}");
    for row in [
        "| IF | 2 |",
        "| SMDP Q | 2 |",
        "| optimal | 2 |",
        "| IF | 5 |",
        "| SMDP Q | 5 |",
    ] {
        assert!(summary.contains(row), "{row} missing from {summary}");
    }
}

#[test]
fn every_experiment_writes_its_folder_and_one_seed_shows_no_interval() {
    let out = out_dir("all");
    let said = experiment("all", "1", "4", "2", &out);
    let names: Vec<String> = files(&out)
        .iter()
        .map(|f| f.0.display().to_string())
        .filter(|n| n.ends_with("summary.md"))
        .collect();
    // every experiment of the library's list, each in its folder (sorted as `files` is)
    let mut every: Vec<String> = (Experiment::All.parts().iter())
        .map(|e| format!("{e}/summary.md"))
        .collect();
    every.sort();
    assert_eq!(names, every);
    assert_eq!(said.lines().count(), every.len(), "{said}");
    let read = |e: &str| std::fs::read_to_string(out.join(e).join("summary.md")).unwrap();
    for e in ["exp2", "noise", "demos", "transfer", "confidence"] {
        assert!(!read(e).contains('±'), "{e}: an interval from one seed");
    }
    assert!(read("table1").contains("| formula of GotoBasket"));
    assert!(read("transfer").contains("transfer runs in large"));
    assert!(read("demos").contains("| IF 1 taught episode | 1 |"));
    // arms that meet other starts (other schedules, other taught episodes) have an
    // optimum each; those of one experiment's one teaching share it
    let optima = |e: &str| {
        read(e)
            .lines()
            .filter(|l| l.starts_with("| optimal"))
            .count()
    };
    assert_eq!(
        optima("confidence"),
        2,
        "exp1's blocks and exp2's random starts"
    );
    assert_eq!(optima("demos"), sorter::experiment::DEMOS.len());
    assert_eq!(optima("exp2"), 1);
    let _ = std::fs::remove_dir_all(&out);
}

//! `sorter experiment confidence` through the real binary: the same tables and per-run CSVs,
//! byte for byte, whatever the number of parallel jobs.

#[path = "common/bin.rs"]
mod common;
use common::{dir as out_dir, sorter};
use std::path::{Path, PathBuf};

fn experiment(jobs: &str, out: &Path) {
    let out = out.to_str().unwrap();
    let o = sorter(&[
        "experiment",
        "confidence",
        "--seeds",
        "2",
        "--episodes",
        "15",
        "--jobs",
        jobs,
        "--out",
        out,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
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
    experiment("1", &a);
    experiment("2", &b);
    let (fa, fb) = (files(&a), files(&b));
    // the table and one CSV per agent, measure and seed: q has one arm, the other three
    // agents one per measure
    let arms = 1 + 3 * sorter::agent::ConfidenceKind::ALL.len();
    assert_eq!(arms, 16);
    assert_eq!(
        fa.len(),
        1 + arms * 2,
        "{:?}",
        fa.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    let table = String::from_utf8(
        fa.iter()
            .find(|f| f.0 == Path::new("confidence.md"))
            .unwrap()
            .1
            .clone(),
    )
    .unwrap();
    assert_eq!(table.lines().count(), 2 + arms, "{table}");
    assert!(table.lines().all(|l| l.starts_with('|')), "{table}");
    for ((pa, da), (pb, db)) in fa.iter().zip(&fb) {
        assert_eq!(pa, pb);
        assert!(
            da == db,
            "{} differs between --jobs 1 and --jobs 2",
            pa.display()
        );
    }
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

#[test]
fn the_rules_table_does_not_depend_on_jobs() {
    let table = |jobs: &str| {
        let out = out_dir(&format!("rules-{jobs}"));
        let dir = out.to_str().unwrap();
        let o = sorter(&[
            "experiment",
            "rules",
            "--seeds",
            "2",
            "--episodes",
            "10",
            "--jobs",
            jobs,
            "--out",
            dir,
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = std::fs::read_to_string(out.join("rules.md")).unwrap();
        let _ = std::fs::remove_dir_all(&out);
        text
    };
    let one = table("1");
    // a header, a rule, the models after the teaching and at the end
    assert_eq!(one.lines().count(), 4, "{one}");
    assert!(one.contains("| after the teaching | 2 |"), "{one}");
    assert_eq!(one, table("2"));
}

#[test]
fn agents_and_measures_pick_the_arms() {
    let out = out_dir("arms");
    let o = sorter(&[
        "experiment",
        "confidence",
        "--seeds",
        "1",
        "--episodes",
        "5",
        "--agents",
        "if,q",
        "--measures",
        "critic",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let table = std::fs::read_to_string(out.join("confidence.md")).unwrap();
    let arms: Vec<Vec<&str>> = table
        .lines()
        .skip(2)
        .map(|l| l.split('|').skip(1).take(2).map(str::trim).collect())
        .collect();
    // Q alone has no measure and stays
    assert_eq!(arms, [["q", "-"], ["if", "critic"]], "{table}");
    let _ = std::fs::remove_dir_all(&out);
}

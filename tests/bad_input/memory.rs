//! The engine's cases of issue 28 run as a tester ran them, in a child `sh -c` under
//! `ulimit -v 4000000` (some 4 GB of address space): each ends with one line on stderr
//! and exit status 1, never an abort. The cheap ones run in CI; the ones that read a
//! 240 MB file are `#[ignore]`d (`cargo test --release --test bad_input memory -- --ignored`).

use crate::common::{FAST, dir, file_in, text};
use std::process::{Command, Output, Stdio};
use std::time::Instant;

/// The address space the issue's cases were tried under, in KiB (`ulimit -v`).
const ULIMIT_KB: u64 = 4_000_000;

/// `sorter args` in `sh -c` under `ulimit -v kb`, killed (and failing) past `FAST`.
fn sorter_under<S: AsRef<std::ffi::OsStr>>(kb: u64, args: &[S]) -> Output {
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -v {kb} && exec \"$0\" \"$@\""))
        .arg(env!("CARGO_BIN_EXE_sorter"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > FAST * 3 {
            let _ = child.kill();
            let _ = child.wait();
            panic!("still running after {:?}", FAST * 3);
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    child.wait_with_output().unwrap()
}

/// One line on stderr that contains `needle`, exit status 1, and no abort or backtrace.
fn refused(out: &Output, needle: &str) {
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert_eq!(err.lines().count(), 1, "not one line: {err}");
    assert!(
        err.starts_with("sorter: ") && err.contains(needle),
        "expected `{needle}` in: {err}"
    );
    assert!(err.len() < 300, "{} characters: {err}", err.len());
}

/// `sorter mln infer` of `mln` (a file of `d`) with an empty database, every atom of
/// `query` open, and `extra` flags.
fn infer(d: &std::path::Path, mln: &str, query: &str, extra: &[&str]) -> Output {
    let mln = file_in(d, "case.mln", mln);
    let empty = file_in(d, "empty.db", "");
    let out = d.join("out");
    let out = out.to_str().unwrap();
    let mut args: Vec<&str> = "mln infer -q".split(' ').collect();
    args.extend([query, "-i", &mln, "-e", &empty, "-r", out]);
    sorter_under(ULIMIT_KB, &[&args[..], extra].concat())
}

#[test]
fn the_engine_s_cases_end_with_one_line_under_4_gb() {
    let d = dir("memory-cases");
    let atoms: Vec<String> = (0..60).map(|i| format!("A{i}")).collect();
    let decls = atoms.join("\n") + "\n";
    let all = atoms.join(",");
    // the conversion to clauses of a disjunction of 30 conjunctions: 2^30 clauses
    let ors: Vec<String> = (0..30)
        .map(|i| format!("(A{} ^ A{})", 2 * i, 2 * i + 1))
        .collect();
    let ors = format!("{decls}1.0 {}\n", ors.join(" v "));
    refused(&infer(&d, &ors, &all, &[]), "exceed the limit of 500000");
    // 14 nested equivalences
    let equivs = (1..15).fold("A0".to_string(), |f, i| format!("({f} <=> A{i})"));
    refused(
        &infer(&d, &format!("{decls}1.0 {equivs}\n"), &all, &[]),
        "exceed the limit of 500000",
    );
    // exact inference over 36 linked atoms with --max-worlds at its largest
    let linked = format!(
        "{}\n1.0 {}\n",
        atoms[..36].join("\n"),
        atoms[..36].join(" ^ ")
    );
    let max = ["--exact", "--max-worlds", "18446744073709551615"];
    refused(
        &infer(&d, &linked, &atoms[..36].join(","), &max),
        "would take about 12.1 TB",
    );
    // --max-ground-clauses raised over a five-variable chain whose 24.3 million ground
    // clauses would take 3.3 GB: past the three quarters of 4 GB the process may take
    let consts: Vec<String> = (1..=30).map(|i| format!("C{i}")).collect();
    let chain = format!(
        "t = {{{}}}\nR(t,t)\nS(t)\n1 R(a,b)^R(b,c)^R(c,d)^R(d,e) => S(a)\n",
        consts.join(",")
    );
    let raised = ["--max-ground-clauses", "30000000"];
    refused(
        &infer(&d, &chain, "R,S", &raised),
        "grounding refused: 24300000 ground clauses would take about 3.3 GB, more than the ",
    );
    // a disjunction of 100,000 copies of one atom is one clause, and runs
    let copies = vec!["A0"; 100_000].join(" v ");
    let o = infer(&d, &format!("A0\n1.0 {copies}\n"), "A0", &["--exact"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    std::fs::remove_dir_all(&d).unwrap();
}

/// A `.db` of `bytes` bytes of `Friends(P.., P..)` lines, in `d`.
fn friends_db(d: &std::path::Path, name: &str, bytes: usize) -> String {
    use std::io::Write;
    let path = d.join(name);
    let mut f = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
    let (mut written, mut i) = (0usize, 0u64);
    while written < bytes {
        // two pseudo-random people of a million, from a fixed sequence
        i = i
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let line = format!(
            "Friends(P{}, P{})\n",
            (i >> 33) % 1_000_000,
            (i >> 13) % 1_000_000
        );
        f.write_all(line.as_bytes()).unwrap();
        written += line.len();
    }
    path.to_str().unwrap().to_string()
}

/// `sorter mln infer` of the smokers with the evidence `db`, writing into `d`.
fn smokers_with(d: &std::path::Path, db: &str) -> Vec<String> {
    let out = d.join("out").to_str().unwrap().to_string();
    let smokers = "tests/data/mln/smokers.mln";
    [
        "mln", "infer", "-i", smokers, "-e", db, "-r", &out, "-q", "Smokes",
    ]
    .map(String::from)
    .to_vec()
}

/// The largest resident set of the children waited for so far, in bytes.
fn children_peak() -> f64 {
    // SAFETY: getrusage writes only the struct it is given.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut usage) };
    usage.ru_maxrss as f64 * 1024.0
}

/// A 240 MB `.db` (under the 256 MiB input cap) is refused at the line whose atoms would
/// take its memory past 1 GB, and a 50 MB one is refused by its domains; neither takes
/// 1 GB on the way.
#[test]
#[ignore = "writes 290 MB of databases and reads them: some 25 s"]
fn large_databases_are_refused_before_1_gb() {
    let d = dir("memory-dbs");
    let big = friends_db(&d, "big.db", 240_000_000);
    let o = sorter_under(ULIMIT_KB, &smokers_with(&d, &big));
    refused(&o, "evidence refused: ");
    refused(
        &o,
        "atoms with the text read would take about 1.0 GB (more than 1.0 GB); list fewer atoms",
    );
    assert!(text(&o.stderr).contains("big.db:"), "{}", text(&o.stderr));
    let fifty = friends_db(&d, "fifty.db", 50_000_000);
    let o = sorter_under(ULIMIT_KB, &smokers_with(&d, &fifty));
    refused(&o, "domains too large");
    let peak = children_peak();
    assert!(peak < 1e9, "a child took {peak} bytes");
    std::fs::remove_dir_all(&d).unwrap();
}

/// An allocation the system refuses (here under a 150 MB address space, reading a 30 MB
/// `.db`) ends the process with one line and exit status 1, not an abort with a
/// backtrace.
#[test]
fn an_allocation_that_fails_ends_with_one_line() {
    let d = dir("memory-alloc");
    let db = friends_db(&d, "thirty.db", 30_000_000);
    let o = sorter_under(150_000, &smokers_with(&d, &db));
    refused(&o, "sorter: out of memory: an allocation of ");
    assert!(
        text(&o.stderr).ends_with(" bytes failed\n"),
        "{}",
        text(&o.stderr)
    );
    std::fs::remove_dir_all(&d).unwrap();
}

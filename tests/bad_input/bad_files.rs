//! Paths that name something other than a regular file, through the real binary: an
//! output that is a device, a FIFO, a socket, a symbolic link or a read-only file, an
//! output that is one of the inputs, an input that is a FIFO. Each is refused at once with
//! one line naming the path and what was expected, and is left as it was.

use crate::common::{FAST, dir, file_in, one_line_error, sorter_within};
use std::os::unix::fs::{FileTypeExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Makes a FIFO at `path` (with the system's `mkfifo`).
fn fifo(path: &Path) -> String {
    let ok = Command::new("mkfifo")
        .arg(path)
        .status()
        .expect("mkfifo runs");
    assert!(ok.success());
    path.to_str().unwrap().to_string()
}

/// The things an output may not replace, made in `d`: (path, what the error says it is,
/// a check that it is still there unchanged). The socket's listener is returned to keep
/// it open.
type Check = Box<dyn Fn()>;
fn not_regular(
    d: &Path,
) -> (
    Vec<(String, &'static str, Check)>,
    std::os::unix::net::UnixListener,
) {
    let mut out: Vec<(String, &'static str, Check)> = Vec::new();
    let f = PathBuf::from(fifo(&d.join("fifo")));
    out.push((
        f.to_str().unwrap().into(),
        "found a FIFO",
        Box::new(move || assert!(std::fs::metadata(&f).unwrap().file_type().is_fifo())),
    ));
    let s = d.join("socket");
    let listener = std::os::unix::net::UnixListener::bind(&s).unwrap();
    out.push((
        s.to_str().unwrap().into(),
        "found a socket",
        Box::new(move || assert!(std::fs::metadata(&s).unwrap().file_type().is_socket())),
    ));
    let target = d.join("target.txt");
    std::fs::write(&target, "kept").unwrap();
    let link = d.join("link");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    out.push((
        link.to_str().unwrap().into(),
        "found a symbolic link",
        Box::new(move || {
            assert!(std::fs::symlink_metadata(&link).unwrap().is_symlink());
            assert_eq!(std::fs::read_to_string(&link).unwrap(), "kept");
        }),
    ));
    let ro = d.join("read-only.txt");
    std::fs::write(&ro, "kept").unwrap();
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o444)).unwrap();
    out.push((
        ro.to_str().unwrap().into(),
        "expected a writable file or a new path, found a read-only file (mode 444)",
        Box::new(move || assert_eq!(std::fs::read_to_string(&ro).unwrap(), "kept")),
    ));
    // a character device of our own, like /dev/null (making one needs root, as the tests
    // run here; elsewhere this case is skipped rather than risk the real /dev/null)
    let null = d.join("null");
    if Command::new("mknod")
        .arg(&null)
        .args(["c", "1", "3"])
        .status()
        .is_ok_and(|s| s.success())
    {
        out.push((
            null.to_str().unwrap().into(),
            "found a character device",
            Box::new(move || {
                assert!(
                    std::fs::metadata(&null)
                        .unwrap()
                        .file_type()
                        .is_char_device()
                )
            }),
        ));
    }
    (out, listener)
}

#[test]
fn outputs_that_are_not_regular_files_are_refused() {
    let d = dir("not-regular");
    let (cases, _listener) = not_regular(&d);
    let mln = "tests/data/mln/smokers.mln";
    let db = "tests/data/mln/smokers.db";
    let train = "tests/data/mln/goto1.db";
    for (path, found, unchanged) in &cases {
        let long_run = ["run", "--episodes", "4000000000", "--agent", "q"];
        let runs: Vec<Vec<&str>> = [
            [&long_run[..], &["--csv", path]].concat(),
            [&long_run[..], &["--decisions", path]].concat(),
            vec![
                "mln",
                "infer",
                "-i",
                mln,
                "-e",
                db,
                "-r",
                path,
                "-q",
                "Smokes",
                "--samples",
                "1000000000",
            ],
        ]
        .into_iter()
        .chain(["learnwts", "learnstruct"].map(|learner| {
            let goto = "tests/data/mln/goto.mln";
            vec![
                "mln", learner, "-i", goto, "-t", train, "-o", path, "-ne", "Goto",
            ]
        }))
        .collect();
        for args in runs {
            let out = sorter_within(FAST, &args);
            one_line_error(&out, &format!("{path}: "));
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(
                err.contains(found)
                    && (err.contains("expected a regular file or a new path")
                        || found.contains("read-only")),
                "{args:?}: {err}"
            );
            unchanged();
        }
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn experiment_outputs_that_are_not_regular_files_are_refused() {
    let d = dir("experiment-out");
    let long = [
        "experiment",
        "exp1",
        "--episodes",
        "4000000000",
        "--seeds",
        "2",
        "--out",
    ];
    // the long-format CSV that is a FIFO
    std::fs::create_dir_all(d.join("exp1")).unwrap();
    let runs = fifo(&d.join("exp1/runs.csv"));
    let mut args = long.to_vec();
    args.push(d.to_str().unwrap());
    one_line_error(
        &sorter_within(FAST, &args),
        &format!(
            "{runs}: cannot write a report file: expected a regular file or a new path, found a FIFO"
        ),
    );
    // the summary that is a symbolic link
    let summary = d.join("exp1/summary.md");
    std::os::unix::fs::symlink("/dev/null", &summary).unwrap();
    std::fs::remove_file(&runs).unwrap();
    one_line_error(
        &sorter_within(FAST, &args),
        &format!(
            "{}: cannot write a report file: expected a regular file or a new path, found a symbolic link",
            summary.display()
        ),
    );
    assert!(std::fs::symlink_metadata(&summary).unwrap().is_symlink());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn an_output_that_is_an_input_is_refused() {
    let d = dir("output-is-input");
    let copy = |from: &str, name: &str| file_in(&d, name, std::fs::read(from).unwrap());
    let mln = copy("tests/data/mln/smokers.mln", "smokers.mln");
    let db = copy("tests/data/mln/smokers.db", "smokers.db");
    let other = copy("tests/data/mln/smokers.db", "other.db");
    // the same file by another name: a hard link
    let linked = d.join("linked.db");
    std::fs::hard_link(&db, &linked).unwrap();
    let linked = linked.to_str().unwrap();
    let dotted = format!("{}/./smokers.mln", d.display());
    for (out, input) in [
        (mln.as_str(), mln.as_str()),
        (dotted.as_str(), mln.as_str()),
        (db.as_str(), db.as_str()),
        (linked, db.as_str()),
    ] {
        let evidence = format!("{other},{db}");
        let args = [
            "mln", "infer", "-i", &mln, "-e", &evidence, "-r", out, "-q", "Cancer",
        ];
        one_line_error(
            &sorter_within(FAST, &args),
            &format!("{out}: expected an output other than the input {input}, found the same file"),
        );
    }
    let train = format!("{other},{db}");
    one_line_error(
        &sorter_within(
            FAST,
            &[
                "mln", "learnwts", "-i", &mln, "-t", &train, "-o", &db, "-ne", "Cancer",
            ],
        ),
        &format!("{db}: expected an output other than the input {db}, found the same file"),
    );
    assert_eq!(
        std::fs::read(&mln).unwrap(),
        std::fs::read("tests/data/mln/smokers.mln").unwrap()
    );
    assert_eq!(
        std::fs::read(&db).unwrap(),
        std::fs::read("tests/data/mln/smokers.db").unwrap()
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn inputs_that_are_fifos_are_refused_at_once() {
    let d = dir("fifo-inputs");
    let f = fifo(&d.join("in.fifo"));
    let r = d.join("out.txt");
    let r = r.to_str().unwrap();
    let expected = format!("{f}: expected a regular file, found a FIFO");
    let mln = "tests/data/mln/goto.mln";
    for args in [
        vec!["mln", "infer", "-i", &f, "-r", r, "-q", "Goto"],
        vec!["mln", "infer", "-i", mln, "-e", &f, "-r", r, "-q", "Goto"],
        vec![
            "mln", "learnwts", "-i", mln, "-t", &f, "-o", r, "-ne", "Goto",
        ],
        vec![
            "mln",
            "learnstruct",
            "-i",
            mln,
            "-t",
            &f,
            "-o",
            r,
            "-ne",
            "Goto",
        ],
    ] {
        one_line_error(&sorter_within(FAST, &args), &expected);
    }
    for cmd in ["run", "experiment", "tui"] {
        let mut args = vec![cmd];
        if cmd == "experiment" {
            args.push("exp2");
        }
        args.extend(["--layout", &f]);
        one_line_error(
            &sorter_within(FAST, &args),
            &format!("{f}: cannot read layout: expected a regular file, found a FIFO"),
        );
    }
    std::fs::remove_dir_all(&d).unwrap();
}

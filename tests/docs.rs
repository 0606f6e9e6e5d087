//! The documentation holds: every relative link of the README, the top-level guides and
//! the user guide in `docs/src` names a file that exists and, where it has a `#fragment`,
//! a heading of that file (by mdBook's rule for heading ids); every chapter of the guide
//! is listed in `docs/src/SUMMARY.md`; and every command their examples show runs as
//! written (made short where it would run long), with the output shown where a `$`
//! prompt shows one. A moved chapter, a renamed section or flag fails here rather than in
//! a reader's hands.
// Test code: an unwrap that fails is a failed test, with its message.
#![allow(clippy::unwrap_used)]

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The Markdown files whose links are checked: the top-level ones and every chapter.
fn documents() -> Vec<PathBuf> {
    let root = root();
    let mut files: Vec<PathBuf> = [
        "README.md",
        "ARCHITECTURE.md",
        "CONTRIBUTING.md",
        "CHANGELOG.md",
    ]
    .iter()
    .map(|f| root.join(f))
    .collect();
    files.extend(chapters());
    files
}

/// Every `.md` file of the guide's source folder, sorted.
fn chapters() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = fs::read_dir(root().join("docs/src"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    files.sort();
    files
}

/// The text of `markdown` outside fenced code blocks and inline code spans, where a
/// bracket is code, not a link.
fn prose(markdown: &str) -> String {
    let mut out = String::new();
    let mut fenced = false;
    for line in markdown.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            out.push('\n');
            continue;
        }
        if !fenced {
            let mut in_code = false;
            for c in line.chars() {
                if c == '`' {
                    in_code = !in_code;
                } else if !in_code {
                    out.push(c);
                }
            }
        }
        out.push('\n');
    }
    out
}

/// The targets of the inline links and images `[text](target)` in `markdown`.
fn links(markdown: &str) -> Vec<String> {
    let text = prose(markdown);
    let mut targets = Vec::new();
    let mut rest = text.as_str();
    while let Some(at) = rest.find("](") {
        let after = &rest[at + 2..];
        match after.find(')') {
            Some(end) => {
                targets.push(after[..end].trim().to_string());
                rest = &after[end..];
            }
            None => break,
        }
    }
    targets
}

/// mdBook's id of a heading: lower case, letters, digits, `-` and `_` kept, spaces made
/// `-`, everything else dropped; a repeated id gets `-1`, `-2`, ... in order.
fn heading_ids(markdown: &str) -> BTreeSet<String> {
    let mut ids = BTreeSet::new();
    let mut fenced = false;
    for line in markdown.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
        }
        if fenced || !line.starts_with('#') {
            continue;
        }
        let title = line.trim_start_matches('#').trim();
        let id: String = title
            .chars()
            .filter_map(|c| {
                if c.is_alphanumeric() || c == '-' || c == '_' {
                    Some(c.to_lowercase().collect::<String>())
                } else if c.is_whitespace() {
                    Some("-".to_string())
                } else {
                    None
                }
            })
            .collect();
        let mut unique = id.clone();
        let mut n = 1;
        while ids.contains(&unique) {
            unique = format!("{id}-{n}");
            n += 1;
        }
        ids.insert(unique);
    }
    ids
}

/// What is wrong with `target`, a link in `from`, if anything.
fn broken(from: &Path, target: &str) -> Option<String> {
    if target.is_empty() || target.contains("://") || target.starts_with("mailto:") {
        return None;
    }
    let (file, fragment) = match target.split_once('#') {
        Some((file, fragment)) => (file, Some(fragment)),
        None => (target, None),
    };
    let path = if file.is_empty() {
        from.to_path_buf()
    } else {
        from.parent().unwrap().join(file)
    };
    if !path.exists() {
        return Some(format!("{target}: no file {}", path.display()));
    }
    let fragment = fragment?;
    let text = fs::read_to_string(&path).ok()?;
    (!heading_ids(&text).contains(fragment)).then(|| format!("{target}: no heading #{fragment}"))
}

#[test]
fn every_relative_link_names_a_file_and_a_heading_that_exist() {
    let mut problems = Vec::new();
    for doc in documents() {
        let text = fs::read_to_string(&doc).unwrap_or_else(|e| panic!("{}: {e}", doc.display()));
        for target in links(&text) {
            if let Some(problem) = broken(&doc, &target) {
                problems.push(format!("{}: {problem}", doc.display()));
            }
        }
    }
    assert!(
        problems.is_empty(),
        "broken links:\n{}",
        problems.join("\n")
    );
}

#[test]
fn every_chapter_is_in_the_summary() {
    let summary = fs::read_to_string(root().join("docs/src/SUMMARY.md")).unwrap();
    let listed: BTreeSet<String> = links(&summary).into_iter().collect();
    let missing: Vec<String> = chapters()
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .filter(|name| name != "SUMMARY.md" && !listed.contains(name))
        .collect();
    assert!(
        missing.is_empty(),
        "chapters missing from SUMMARY.md: {missing:?}"
    );
}

/// One command of a guide: the document and line it is on, its words after `sorter`
/// (or `cat` and a file), and, in a `$`-prompt block, the output shown below it.
struct Example {
    at: String,
    words: Vec<String>,
    shown: Option<String>,
}

/// The commands of `markdown`'s code blocks: every `sorter` line of an `sh` block (a
/// trailing `# comment` dropped, `&&` splitting two commands), and every `$ sorter` or
/// `$ cat` line of another block with the lines up to the next prompt as its output.
/// Synopsis lines (with `[`, `|` or `...`) are not commands.
fn examples(name: &str, markdown: &str) -> Vec<Example> {
    let mut out: Vec<Example> = vec![];
    let mut block: Option<String> = None;
    for (i, line) in markdown.lines().enumerate() {
        let at = format!("{name}:{}", i + 1);
        if let Some(fence) = line.trim_start().strip_prefix("```") {
            block = match block {
                None => Some(fence.trim().to_string()),
                Some(_) => None,
            };
            continue;
        }
        let Some(lang) = &block else { continue };
        let prompted = line.strip_prefix("$ ");
        let command = match (lang.as_str(), prompted) {
            ("sh", _) => Some(line.split(" #").next().unwrap_or("")),
            (_, Some(command)) => Some(command),
            _ => None,
        };
        match command {
            Some(c) if c.starts_with("sorter") || (prompted.is_some() && c.starts_with("cat ")) => {
                if c.contains(['[', '|']) || c.contains("...") {
                    continue;
                }
                for part in c.split("&&") {
                    out.push(Example {
                        at: at.clone(),
                        words: part.split_whitespace().map(String::from).collect(),
                        shown: prompted.map(|_| String::new()),
                    });
                }
            }
            _ if prompted.is_none() && lang != "sh" => {
                if let Some(Example {
                    shown: Some(shown), ..
                }) = out.last_mut()
                {
                    shown.push_str(line);
                    shown.push('\n');
                }
            }
            _ => {}
        }
    }
    out
}

/// Replaces the value of `flag` in `words` by `value(old)`, or adds `flag default`.
fn cap(words: &mut Vec<String>, flag: &str, value: impl Fn(&str) -> String, default: &str) {
    match words.iter().position(|w| w == flag) {
        Some(i) if i + 1 < words.len() => words[i + 1] = value(&words[i + 1]),
        _ => words.extend([flag.to_string(), default.to_string()]),
    }
}

/// The command as the test runs it in `dir`: long runs made short, long-running ones
/// asked for their help (which parses every flag before it), `None` for what cannot run
/// here (a merge of folders that the guide's earlier commands did not make: they come
/// from other machines).
fn made_short(words: &[String], dir: &Path) -> Option<Vec<String>> {
    let mut w: Vec<String> = words.iter().skip(1).cloned().collect();
    let smaller = |most: u64| {
        move |v: &str| {
            v.parse::<u64>()
                .map_or(v.to_string(), |n| n.min(most).to_string())
        }
    };
    match w.first().map(String::as_str) {
        // the app and the server wait for a person: their flags are checked, no more
        None | Some("tui") | Some("serve") => w.push("--help".into()),
        Some("experiment")
            if w.get(1).is_some_and(|n| n == "merge")
                && !w[2..]
                    .iter()
                    .take_while(|x| !x.starts_with("--"))
                    .all(|f| dir.join(f).is_dir()) =>
        {
            return None;
        }
        Some("experiment") if w.get(1).is_some_and(|n| n != "merge") => {
            // one seed: a range's first (1..15 and 16..30 stay apart), else seed 1
            let first = |v: &str| match v.split_once("..") {
                Some((a, _)) => format!("{a}..{a}"),
                None => "1".to_string(),
            };
            cap(&mut w, "--seeds", first, "1");
            cap(&mut w, "--episodes", smaller(10), "10");
        }
        Some("run") if !w.iter().any(|x| x == "--load") => {
            cap(&mut w, "--episodes", smaller(30), "30")
        }
        Some("explain") => cap(&mut w, "--episode", smaller(20), "9"),
        _ => {}
    }
    Some(w)
}

#[test]
fn the_guides_commands_run_as_written() {
    let scratch = std::env::temp_dir().join(format!("sorter-docs-{}", std::process::id()));
    let mut failures = vec![];
    let mut ran = 0;
    for doc in documents() {
        let text = fs::read_to_string(&doc).unwrap();
        let name = doc.strip_prefix(root()).unwrap().display().to_string();
        let examples = examples(&name, &text);
        if examples.is_empty() {
            continue;
        }
        // each document in a folder of its own, where the repository's data is at hand
        let _ = fs::remove_dir_all(&scratch);
        fs::create_dir_all(&scratch).unwrap();
        for data in ["tests", "layouts"] {
            std::os::unix::fs::symlink(root().join(data), scratch.join(data)).unwrap();
        }
        for e in examples {
            let output = if e.words[0] == "cat" {
                fs::read_to_string(scratch.join(&e.words[1]))
                    .unwrap_or_else(|err| format!("cat: {err}\n"))
            } else {
                let Some(args) = made_short(&e.words, &scratch) else {
                    continue;
                };
                let o = std::process::Command::new(env!("CARGO_BIN_EXE_sorter"))
                    .args(&args)
                    .current_dir(&scratch)
                    .stdin(std::process::Stdio::null())
                    .output()
                    .unwrap();
                if e.shown.is_none() && !o.status.success() {
                    failures.push(format!(
                        "{}: `sorter {}` failed: {}",
                        e.at,
                        args.join(" "),
                        String::from_utf8_lossy(&o.stderr)
                    ));
                }
                format!(
                    "{}{}",
                    String::from_utf8_lossy(&o.stdout),
                    String::from_utf8_lossy(&o.stderr)
                )
            };
            ran += 1;
            if let Some(shown) = e.shown {
                let trim = |s: &str| {
                    s.lines()
                        .map(str::trim_end)
                        .collect::<Vec<_>>()
                        .join("\n")
                        .trim_end()
                        .to_string()
                };
                if trim(&output) != trim(&shown) {
                    failures.push(format!(
                        "{}: `{}` printed\n{output}\nwhere the guide shows\n{shown}",
                        e.at,
                        e.words.join(" ")
                    ));
                }
            }
        }
    }
    let _ = fs::remove_dir_all(&scratch);
    assert!(ran > 30, "only {ran} commands found");
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

#[test]
fn commands_are_found_and_made_short() {
    let doc = "```sh\nsorter run --seed 1   # a run\nsorter x [--y N]\n```\n```\n$ sorter mln help\nusage\n$ cat f\n```\n";
    let found = examples("d.md", doc);
    let words: Vec<String> = found.iter().map(|e| e.words.join(" ")).collect();
    assert_eq!(words, ["sorter run --seed 1", "sorter mln help", "cat f"]);
    assert_eq!(found[1].shown.as_deref(), Some("usage\n"));
    assert_eq!(found[0].at, "d.md:2");
    let short = |c: &str| {
        let w: Vec<String> = c.split_whitespace().map(String::from).collect();
        made_short(&w, Path::new("/nonexistent")).map(|w| w.join(" "))
    };
    assert_eq!(
        short("sorter run --episodes 1000").unwrap(),
        "run --episodes 30"
    );
    assert_eq!(
        short("sorter experiment all --seeds 16..30").unwrap(),
        "experiment all --seeds 16..16 --episodes 10"
    );
    assert_eq!(short("sorter tui --ascii").unwrap(), "tui --ascii --help");
    assert_eq!(short("sorter experiment merge a b"), None);
}

#[test]
fn the_readme_is_a_front_door() {
    let readme = fs::read_to_string(root().join("README.md")).unwrap();
    let lines = readme.lines().count();
    assert!(
        lines <= 300,
        "README.md has {lines} lines: the reference belongs in docs/src"
    );
}

#[test]
fn the_checker_finds_what_is_broken() {
    let from = root().join("docs/src/app.md");
    assert_eq!(broken(&from, "saves.md"), None);
    assert!(broken(&from, "no-such-chapter.md").is_some());
    assert!(broken(&from, "saves.md#no-such-heading").is_some());
    assert_eq!(broken(&from, "https://example.org/x.md"), None);
    let ids = heading_ids("# A title (`sorter x`)\n## Twice\n## Twice\n```\n# code\n```\n");
    let expected: BTreeSet<String> = ["a-title-sorter-x", "twice", "twice-1"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    assert_eq!(ids, expected);
    assert_eq!(
        links("see [a](b.md) and `[c](d.md)`\n```\n[e](f.md)\n```"),
        vec!["b.md"]
    );
}

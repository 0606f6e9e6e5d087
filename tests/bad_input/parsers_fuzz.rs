//! Fuzzing the four parsers of user files (layouts, `.mln`, `.db`, saved sessions) with random text and
//! with mutations of real files (lines deleted, doubled, swapped, tokens and control
//! characters spliced in, the file cut short). Whatever the input: no panic, and an error
//! names the file and a line (a layout error also the key or table it is about), with no
//! raw control character in it, and a line of at most some 300 characters (long values
//! cut). From a fixed seed, so every run tries the same inputs: `cases()` per parser and
//! kind of input (random, mutated), 10000 inputs per parser in CI, a few seconds for all
//! four in a release build. At scale, `SORTER_FUZZ_CASES=N` runs N inputs per parser,
//! and `--nocapture` shows each parser's slowest input as it is met:
//! `SORTER_FUZZ_CASES=1000000 cargo test --release --test bad_input parsers_fuzz -- --nocapture`.

use proptest::prelude::*;
use sorter::domain::Layout;
use sorter::mln::{Database, Mln, MlnError};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// Inputs per parser and kind: half of `SORTER_FUZZ_CASES`, 5000 without it.
fn cases() -> u32 {
    std::env::var("SORTER_FUZZ_CASES")
        .ok()
        .and_then(|n| n.parse::<u32>().ok())
        .map_or(5000, |n| (n / 2).max(1))
}

fn config() -> ProptestConfig {
    config_of(cases())
}

/// The longest error line a parser may give: the message's 300 characters and the
/// file's place before it.
const LONGEST_LINE: usize = 340;

/// Runs `check` on `text`, and shows the input when it is the slowest `parser` has met
/// (in microseconds, kept in `slowest`).
fn timed(
    parser: &str,
    slowest: &AtomicU64,
    text: &str,
    check: fn(&str) -> Result<(), TestCaseError>,
) -> Result<(), TestCaseError> {
    let start = Instant::now();
    let result = check(text);
    let micros = start.elapsed().as_micros() as u64;
    if micros > slowest.fetch_max(micros, Ordering::Relaxed) {
        let head: String = text.chars().take(60).collect();
        eprintln!(
            "{parser}: slowest input so far {micros} us, {} bytes: {head:?}",
            text.len()
        );
    }
    result
}

static SLOWEST: [AtomicU64; 4] = [
    AtomicU64::new(0),
    AtomicU64::new(0),
    AtomicU64::new(0),
    AtomicU64::new(0),
];

fn config_of(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20260610),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

const SMOKERS_MLN: &str = include_str!("../data/mln/smokers.mln");
const GOTO_MLN: &str = include_str!("../data/mln/goto.mln");
const SMOKERS_DB: &str = include_str!("../data/mln/smokers.db");
const GOTO_DB: &str = include_str!("../data/mln/goto1.db");
const CLASSIC: &str = include_str!("../../layouts/classic.toml");
const LARGE: &str = include_str!("../../layouts/large.toml");

/// Pieces spliced into files: the syntax of all three formats, odd numbers, controls.
const TOKENS: [&str; 40] = [
    "=",
    "[",
    "]",
    "[[",
    "]]",
    "{",
    "}",
    "(",
    ")",
    ",",
    "\"",
    "'",
    "\"\"\"",
    "#",
    "//",
    "/*",
    "*/",
    "!",
    "^",
    " v ",
    "=>",
    "<=>",
    ".",
    "+",
    "EXIST x",
    "\n",
    "\u{1b}[2J",
    "\0",
    "\t",
    "\r",
    "\u{feff}",
    "1e400",
    "-1",
    "3.5",
    "true",
    "\"x\"",
    "[timing]",
    "[[positions]]",
    "name = \"P1\"",
    "Smokes(Anna)",
];

/// Random text: mostly the formats' own characters, some controls, some anything.
fn random_text() -> impl Strategy<Value = String> {
    let c = prop_oneof![
        6 => prop::sample::select(
            "abxyzABPQ019 =[]{}(),.!^v<>\"'#/*+-_\n\t".chars().collect::<Vec<_>>()
        ),
        1 => (0u32..32).prop_map(|c| char::from_u32(c).unwrap()),
        1 => any::<char>(),
    ];
    prop::collection::vec(c, 0..200).prop_map(|v| v.into_iter().collect())
}

/// One edit of a file.
#[derive(Debug, Clone)]
enum Edit {
    DeleteLine(usize),
    DoubleLine(usize),
    SwapLines(usize, usize),
    Splice(usize, usize, usize),
    Cut(usize),
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    let n = usize::MAX;
    let edit = prop_oneof![
        1 => (0..n).prop_map(Edit::DeleteLine),
        1 => (0..n).prop_map(Edit::DoubleLine),
        1 => (0..n, 0..n).prop_map(|(a, b)| Edit::SwapLines(a, b)),
        4 => (0..n, 0usize..8, 0..TOKENS.len()).prop_map(|(at, len, t)| Edit::Splice(at, len, t)),
        1 => (0..n).prop_map(Edit::Cut),
    ];
    prop::collection::vec(edit, 1..6)
}

/// `text` with the edits applied in turn (positions taken modulo the length).
fn mutate(text: &str, edits: &[Edit]) -> String {
    let mut text = text.to_string();
    for e in edits {
        let mut lines: Vec<String> = text.split('\n').map(str::to_string).collect();
        let n = lines.len();
        match *e {
            Edit::DeleteLine(i) => {
                lines.remove(i % n);
            }
            Edit::DoubleLine(i) => lines.insert(i % n, lines[i % n].clone()),
            Edit::SwapLines(a, b) => lines.swap(a % n, b % n),
            Edit::Splice(at, len, t) => {
                let start = floor(&text, at % (text.len() + 1));
                let end = floor(&text, (start + len).min(text.len()));
                text.replace_range(start..end, TOKENS[t]);
                continue;
            }
            Edit::Cut(at) => {
                let at = floor(&text, at % (text.len() + 1));
                text.truncate(at);
                continue;
            }
        }
        text = lines.join("\n");
    }
    text
}

fn floor(text: &str, mut i: usize) -> usize {
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// A layout error names the file, a line and a column, then a key or a table.
fn check_layout(text: &str) -> Result<(), TestCaseError> {
    let Err(e) = Layout::from_toml(text, "room.toml") else {
        return Ok(());
    };
    let shown = e.to_string();
    prop_assert!(e.line >= 1 && e.col >= 1, "{shown}");
    prop_assert!(shown.chars().count() <= LONGEST_LINE, "too long: {shown}");
    prop_assert!(
        !shown.chars().any(char::is_control),
        "raw control: {shown:?}"
    );
    let prefix = format!("room.toml:{}:{}: ", e.line, e.col);
    let rest = shown.strip_prefix(&prefix).unwrap_or("");
    prop_assert!(
        ["key `", "keys `", "table `", "top-level table: "]
            .iter()
            .any(|p| rest.starts_with(p)),
        "names no key or table: {shown}\n{text}"
    );
    Ok(())
}

/// An `.mln` or `.db` error is a syntax or type error at a line of the file.
fn check_mln_error(result: Result<(), MlnError>, file: &str) -> Result<(), TestCaseError> {
    let Err(e) = result else { return Ok(()) };
    let shown = e.to_string();
    prop_assert!(shown.chars().count() <= LONGEST_LINE, "too long: {shown}");
    prop_assert!(
        !shown.chars().any(char::is_control),
        "raw control: {shown:?}"
    );
    match e {
        MlnError::Parse {
            file: f, line, col, ..
        } => prop_assert!(f == file && line >= 1 && col >= 1, "{shown}"),
        other => prop_assert!(false, "not a file error: {other}"),
    }
    Ok(())
}

fn check_mln(text: &str) -> Result<(), TestCaseError> {
    check_mln_error(Mln::parse(text, "f.mln").map(drop), "f.mln")
}

fn check_db(text: &str) -> Result<(), TestCaseError> {
    let mln = Mln::parse(&format!("{SMOKERS_MLN}\n{GOTO_MLN}"), "both.mln").unwrap();
    check_mln_error(Database::parse(text, "f.db", &mln).map(drop), "f.db")
}

// One random and one mutated test per parser, so that proptest reports and shrinks a
// failure of one parser apart from the others.
proptest! {
    #![proptest_config(config())]

    #[test]
    fn layouts_random(text in random_text()) {
        timed("layout", &SLOWEST[0], &text, check_layout)?;
    }

    #[test]
    fn layouts_mutated(large in any::<bool>(), e in edits()) {
        let text = mutate(if large { LARGE } else { CLASSIC }, &e);
        timed("layout", &SLOWEST[0], &text, check_layout)?;
    }

    #[test]
    fn mln_random(text in random_text()) {
        timed(".mln", &SLOWEST[1], &text, check_mln)?;
    }

    #[test]
    fn mln_mutated(goto in any::<bool>(), e in edits()) {
        let text = mutate(if goto { GOTO_MLN } else { SMOKERS_MLN }, &e);
        timed(".mln", &SLOWEST[1], &text, check_mln)?;
    }

    #[test]
    fn db_random(text in random_text()) {
        timed(".db", &SLOWEST[2], &text, check_db)?;
    }

    #[test]
    fn db_mutated(goto in any::<bool>(), e in edits()) {
        let text = mutate(if goto { GOTO_DB } else { SMOKERS_DB }, &e);
        timed(".db", &SLOWEST[2], &text, check_db)?;
    }
}

/// A small session's file: taught, models learned, one episode alone, stopped mid-way.
fn small_save() -> &'static str {
    static TEXT: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    TEXT.get_or_init(|| {
        use sorter::agent::{AgentKind, SessionConfig};
        use sorter::domain::StartMode;
        let mut c = SessionConfig::new(Layout::classic(), AgentKind::If, StartMode::Random, 4);
        c.train_episodes = 1;
        c.teacher = sorter::instruct::TeacherKind::Noisy(0.3);
        let mut s = sorter::experiment::run(c, 1, &mut |_, _| {}).unwrap();
        s.step();
        sorter::save::to_toml(&s)
    })
}

/// A save that does not load says so in one line naming the file, with no raw control.
fn check_save(text: &str) -> Result<(), TestCaseError> {
    let Err(e) = sorter::save::from_toml(text, "s.toml") else {
        return Ok(());
    };
    let shown = e.to_string();
    prop_assert!(shown.starts_with("s.toml"), "{shown}");
    prop_assert!(shown.chars().count() <= LONGEST_LINE, "too long: {shown}");
    prop_assert!(
        !shown.chars().any(char::is_control),
        "raw control: {shown:?}"
    );
    Ok(())
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn saves_random(text in random_text()) {
        timed("session", &SLOWEST[3], &text, check_save)?;
    }

    #[test]
    fn saves_mutated(e in edits()) {
        let text = mutate(small_save(), &e);
        timed("session", &SLOWEST[3], &text, check_save)?;
    }
}

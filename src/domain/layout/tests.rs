//! The layout's tests: the embedded rooms, the round trip through `to_toml`, and every
//! error a layout file can give, at its line and column and naming its key.

use super::*;

#[test]
fn classic_is_the_papers_room() {
    let l = Layout::classic();
    assert_eq!((l.objects, l.baskets, l.positions.len()), (3, 3, 6));
    assert!(l.pinned.iter().all(Option::is_some));
}

#[test]
fn a_layout_written_as_toml_reads_back_as_itself() {
    for layout in [Layout::classic(), Layout::large()] {
        let again = Layout::from_toml(&layout.to_toml(), &layout.name).unwrap();
        assert_eq!(again, layout, "{}", layout.name);
    }
}

#[test]
fn large_loads() {
    let l = Layout::load(Path::new("layouts/large.toml")).unwrap();
    assert_eq!((l.objects, l.baskets, l.positions.len()), (4, 4, 8));
    assert!(l.pinned.iter().all(Option::is_none));
}

fn bad(edit: impl Fn(&str) -> String) -> LayoutError {
    Layout::from_toml(&edit(CLASSIC_TOML), "room.toml").unwrap_err()
}

fn line_of(needle: &str, text: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

/// Each case (replace this, by that, the message, the line holding `at`, its n-th
/// occurrence) is refused with the message at that line of room.toml.
fn assert_named(cases: &[(&str, &str, &str, &str, usize)]) {
    for &(from, to, message, at, nth) in cases {
        let text = CLASSIC_TOML.replace(from, to);
        let e = bad(|t| t.replace(from, to));
        assert!(e.to_string().contains(message), "{e} should say {message}");
        assert_eq!(e.file, "room.toml");
        let line = text
            .lines()
            .enumerate()
            .filter(|(_, l)| l.contains(at))
            .nth(nth)
            .unwrap()
            .0
            + 1;
        assert_eq!(e.line, line, "{e}: line for {message}");
    }
}

#[test]
fn an_unknown_key_a_twice_named_position_and_a_crowded_room_are_named() {
    assert_named(&[
        (
            "step_cap = 200",
            "step_cap = 200\ncolour = 3",
            "key `colour`: unknown key `colour`",
            "colour = 3",
            0,
        ),
        (
            "name = \"P2\"",
            "name = \"P1\"",
            "duplicate position `P1`",
            "name = \"P1\"",
            1,
        ),
        (
            "objects = 3",
            "objects = 7",
            "10 things need at least 10 positions",
            "[[positions]]",
            0,
        ),
    ]);
}

#[test]
fn bad_colours_are_named() {
    assert_named(&[
        (
            "[\"red\", \"green\", \"blue\"]",
            "[\"red\"]",
            "at least 2 colours",
            "palette =",
            0,
        ),
        (
            "\"blue\"]",
            "\"mauve\"]",
            "unknown colour `mauve`",
            "palette =",
            0,
        ),
    ]);
}

#[test]
fn numbers_out_of_range_are_named() {
    assert_named(&[
        (
            "noise_sd = 0.1",
            "noise_sd = -0.5",
            "expected a number >= 0",
            "noise_sd",
            0,
        ),
        (
            "speed = 2.0",
            "speed = -2.0",
            "expected a positive number",
            "speed =",
            0,
        ),
        (
            "step_cap = 200",
            "step_cap = 5",
            "expected at least 12",
            "step_cap",
            0,
        ),
        (
            "speed = 2.0",
            "speed = 1e-300",
            "expected a positive number from 0.000001 to 1000000",
            "speed =",
            0,
        ),
    ]);
}

#[test]
fn bad_placements_are_named() {
    assert_named(&[
        (
            "B3 = \"P6\"",
            "B3 = \"P9\"",
            "no position named `P9`",
            "B3 =",
            0,
        ),
        (
            "B3 = \"P6\"",
            "B3 = \"P5\"",
            "position `P5` is taken twice",
            "B3 =",
            0,
        ),
        (
            "B3 = \"P6\"",
            "B4 = \"P6\"",
            "expected a thing O1..O3 or B1..B3",
            "B4 =",
            0,
        ),
    ]);
}

#[test]
fn bad_coordinates_are_named() {
    assert_named(&[
        (
            "x = 4.0\ny = 0.0",
            "x = 0.0\ny = 0.0",
            "stands at (0, 0) like `P1`",
            "x = 0.0",
            1,
        ),
        (
            "x = 4.0\ny = 0.0",
            "x = 1e300\ny = 0.0",
            "expected a coordinate from -1000000 to 1000000, found 1e300",
            "x = 1e300",
            0,
        ),
    ]);
}

#[test]
fn odd_names_and_spellings_are_refused_where_they_stand() {
    assert_named(&[
        (
            "O1 = \"P1\"",
            "O01 = \"P1\"",
            "expected a thing O1..O3",
            "O01 =",
            0,
        ),
        (
            "O1 = \"P1\"",
            "\"O+1\" = \"P1\"",
            "expected a thing O1..O3",
            "\"O+1\"",
            0,
        ),
        (
            "O1 = \"P1\"",
            "O0 = \"P1\"",
            "expected a thing O1..O3",
            "O0 =",
            0,
        ),
        // `c<N>` names colours the experiments invent; a layout uses the listed names
        (
            "\"blue\"]",
            "\"c255\"]",
            "unknown colour `c255`",
            "palette =",
            0,
        ),
        (
            "\"blue\"]",
            "\"c0\"]",
            "unknown colour `c0`",
            "palette =",
            0,
        ),
        (
            "name = \"classic\"",
            "name = \"a\\u001b[31mred\"",
            "key `name`: expected a name without control characters",
            "name = \"a",
            0,
        ),
        (
            "name = \"P2\"",
            "name = \"P\\t2\"",
            "key `positions.name`: expected a name without control characters",
            "name = \"P\\t2\"",
            0,
        ),
    ]);
}

#[test]
fn at_most_256_positions() {
    // a state keeps position indices in a byte: P300 was stored as P44
    let with = |n: usize| {
        let mut t = CLASSIC_TOML[..CLASSIC_TOML.find("[[positions]]").unwrap()].to_string();
        for k in 1..=n {
            t.push_str(&format!(
                "[[positions]]\nname = \"P{k}\"\nx = {k}.0\ny = 0.0\n"
            ));
        }
        t
    };
    assert_eq!(
        Layout::from_toml(&with(256), "room.toml")
            .unwrap()
            .positions
            .len(),
        256
    );
    let e = Layout::from_toml(&with(257), "room.toml").unwrap_err();
    assert!(
        e.to_string()
            .contains("key `positions`: expected at most 256 positions, found 257"),
        "{e}"
    );
    assert_eq!(e.line, line_of("[[positions]]", &with(1)));
}

#[test]
fn columns_count_characters_not_bytes() {
    // `Ö` is two bytes: the value after `"Ö1" = ` starts in column 8
    let e = bad(|t| t.replace("O1 = \"P1\"", "\"Ö1\" = \"P1\""));
    assert!(e.to_string().contains("key `placement.Ö1`"), "{e}");
    assert_eq!(e.col, 8, "{e}");
    assert_eq!(line_col("ab\nÄÖx", 7), (2, 3));
    // an offset inside a character counts as that character
    assert_eq!(line_col("ÄÖ", 3), (1, 2));
}

#[test]
fn toml_errors_name_their_key() {
    // (replace this, by that, the whole message after `room.toml:`)
    let cases = [
        (
            "objects = 3",
            "name = \"again\"",
            "3:1: key `name`: given twice",
        ),
        (
            "speed = 2.0",
            "speed = \"x\"",
            "12:9: key `timing.speed`: expected a number, found a string \"x\"",
        ),
        (
            "speed = 2.0",
            "speed = 2.0\nspeed = 3.0",
            "13:1: key `timing.speed`: given twice",
        ),
        (
            "objects = 3",
            "objects = [3]",
            "3:11: key `objects`: expected a whole number, found an array",
        ),
        (
            "speed = 2.0",
            "sped = 2.0",
            "12:1: key `timing.sped`: unknown key `sped` (expected `speed` or `noise_sd`)",
        ),
        ("speed = 2.0", "", "10:1: key `timing.speed`: missing"),
        (
            "[timing]",
            "[timing",
            "10:8: table `timing`: unclosed table, expected `]`",
        ),
        (
            "objects = 3",
            "objects = 3\n@",
            "4:2: top-level table: key with no value, expected `=`",
        ),
        (
            "O1 = \"P1\"",
            "O1 = \"P\\u001b[2J\"",
            "48:6: key `placement.O1`: no position named `P\\u{1b}[2J`",
        ),
    ];
    for (from, to, message) in cases {
        let e = bad(|t| t.replacen(from, to, 1));
        assert_eq!(e.to_string(), format!("room.toml:{message}"));
    }
}

#[test]
fn missing_key_and_malformed_toml() {
    let e = bad(|t| t.replace("baskets = 3\n", ""));
    assert!(e.to_string().contains("key `baskets`: missing"), "{e}");
    let e = bad(|t| t.replace("objects = 3", "objects = = 3"));
    assert_eq!(e.line, line_of("objects = ", CLASSIC_TOML));
    let e = Layout::load(Path::new("/dev/zero")).unwrap_err();
    assert!(
        e.to_string()
            .contains("cannot read layout: expected a regular file, found a character device"),
        "{e}"
    );
    let dir = std::env::temp_dir().join(format!("sorter-layout-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("latin1.toml");
    std::fs::write(&p, b"name = \"ok\"\nobjects = 3 # \xe9t\xe9\n").unwrap();
    let e = Layout::load(&p).unwrap_err();
    assert_eq!((e.line, e.col), (2, 15), "{e}");
    assert!(e.to_string().contains("expected UTF-8 text"), "{e}");
    let e = Layout::load(&dir).unwrap_err();
    assert!(e.to_string().contains("cannot read layout"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
    let e = Layout::load(Path::new("no/such/room.toml")).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("no/such/room.toml: cannot read layout"),
        "{e}"
    );
}

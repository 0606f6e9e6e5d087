//! DESIGN.md's per-episode CSV.

use crate::agent::EpisodeRow;
use std::borrow::Cow;
use std::fmt::Write;

pub const CSV_HEADER: &str = "seed,episode,phase,steps,optimal_steps,return,wrong_drops,duration,truncated,frac_pi,frac_phi,frac_q,optimal_return";

/// The CSV text, header first; fixed decimals so equal runs give equal bytes.
pub fn csv_text(rows: &[EpisodeRow]) -> String {
    let mut out = String::with_capacity(64 * (rows.len() + 1));
    out.push_str(CSV_HEADER);
    out.push('\n');
    for r in rows {
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{:.4},{},{:.4},{:.4},{:.4},{}",
            r.seed,
            r.episode,
            r.phase,
            r.steps,
            r.optimal_steps,
            r.ret,
            r.wrong_drops,
            r.duration,
            r.truncated,
            r.frac_pi,
            r.frac_phi,
            r.frac_q,
            r.optimal_return
        );
    }
    out
}

/// A CSV field in double quotes, inner quotes doubled (RFC 4180).
pub(super) fn quoted(s: &str) -> String {
    format!("\"{}\"", s.replace('"', "\"\""))
}

/// A CSV field as RFC 4180 writes it: quoted where it holds a comma, a quote or a line
/// break (an arm's label, `IF margin, exp1`, has a comma), else as it is.
pub(super) fn field(s: &str) -> Cow<'_, str> {
    if s.contains([',', '"', '\n', '\r']) {
        Cow::Owned(quoted(s))
    } else {
        Cow::Borrowed(s)
    }
}

/// The fields of one CSV line, quoted ones unquoted (RFC 4180, no line break inside a
/// field).
pub(super) fn fields(line: &str) -> Result<Vec<String>, String> {
    let mut out = vec![];
    let mut chars = line.chars().peekable();
    loop {
        let mut field = String::new();
        if chars.peek() == Some(&'"') {
            chars.next();
            loop {
                match chars.next() {
                    Some('"') if chars.peek() == Some(&'"') => {
                        chars.next();
                        field.push('"');
                    }
                    Some('"') => break,
                    Some(c) => field.push(c),
                    None => {
                        return Err("expected a closing quote, found the end of the line".into());
                    }
                }
            }
            if !matches!(chars.peek(), None | Some(',')) {
                return Err("expected a comma after a quoted field".into());
            }
        }
        while let Some(&c) = chars.peek() {
            if c == ',' {
                break;
            }
            field.push(c);
            chars.next();
        }
        out.push(field);
        if chars.next().is_none() {
            return Ok(out);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_round_trip_through_quoting() {
        let cells = ["1", "IF margin, exp1", "say \"hi\"", "", "x"];
        let line: Vec<String> = cells.iter().map(|c| field(c).into_owned()).collect();
        let line = line.join(",");
        assert_eq!(line, "1,\"IF margin, exp1\",\"say \"\"hi\"\"\",,x");
        assert_eq!(fields(&line).unwrap(), cells);
        assert!(fields("\"open").is_err());
        assert!(fields("\"a\"b").is_err());
    }
}

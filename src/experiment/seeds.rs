//! The seeds an experiment runs: `N` (seeds 1 to N), a range `A..B` (A to B, both
//! included) or a list of those (`1..10,15,20..22`). A range lets several machines share
//! one experiment (each runs a range, `sorter experiment merge` joins them), and a list
//! re-runs the seeds a table singled out.

use std::fmt;

/// The most seeds one experiment runs: each is a run of every arm.
pub const MAX_SEEDS: usize = 10_000;

/// Seeds in increasing order, without repeats.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SeedList(Vec<u64>);

impl SeedList {
    /// `seeds`, sorted, when they are between 1 and [`MAX_SEEDS`] many and none repeats.
    pub fn new(mut seeds: Vec<u64>) -> Result<SeedList, String> {
        seeds.sort_unstable();
        if let Some(pair) = seeds.windows(2).find(|p| p[0] == p[1]) {
            return Err(format!("expected each seed once, found {} twice", pair[0]));
        }
        if seeds.is_empty() || seeds.len() > MAX_SEEDS {
            return Err(format!(
                "expected from 1 to {MAX_SEEDS} seeds, found {}",
                seeds.len()
            ));
        }
        Ok(SeedList(seeds))
    }

    pub fn seeds(&self) -> &[u64] {
        &self.0
    }

    /// The consecutive runs of the list, as (first, last) pairs.
    fn ranges(&self) -> Vec<(u64, u64)> {
        let mut ranges: Vec<(u64, u64)> = vec![];
        for &s in &self.0 {
            match ranges.last_mut() {
                Some((_, last)) if last.checked_add(1) == Some(s) => *last = s,
                _ => ranges.push((s, s)),
            }
        }
        ranges
    }
}

/// The canonical spelling: `N` for seeds 1 to N, else the ranges and single seeds
/// joined by commas. Two runs over the same seeds spell them alike, so a merged report
/// records the command a single run would have.
impl fmt::Display for SeedList {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let ranges = self.ranges();
        if let [(1, n)] = ranges[..] {
            return write!(f, "{n}");
        }
        let parts: Vec<String> = (ranges.iter())
            .map(|&(a, z)| {
                if a == z {
                    a.to_string()
                } else {
                    format!("{a}..{z}")
                }
            })
            .collect();
        f.write_str(&parts.join(","))
    }
}

impl std::str::FromStr for SeedList {
    type Err = String;

    fn from_str(s: &str) -> Result<SeedList, String> {
        let number = |t: &str| {
            t.trim().parse::<u64>().map_err(|_| {
                let shown = crate::escape::escape_controls(t);
                format!("expected N, A..B or a list of them (1..10,15), found `{shown}`")
            })
        };
        let parts: Vec<&str> = s.split(',').collect();
        if let [one] = parts[..]
            && !one.contains("..")
        {
            let n = number(one)?;
            if n == 0 || n > MAX_SEEDS as u64 {
                return Err(format!("expected from 1 to {MAX_SEEDS} seeds, found {n}"));
            }
            return SeedList::new((1..=n).collect());
        }
        let mut seeds = vec![];
        for part in parts {
            let (a, z) = match part.split_once("..") {
                Some((a, z)) => (number(a)?, number(z)?),
                None => (number(part)?, number(part)?),
            };
            if a > z {
                return Err(format!(
                    "expected a range A..B with A <= B, found `{a}..{z}`"
                ));
            }
            // counted before it is collected: 1..18446744073709551615 is refused, not held
            if (z - a) as usize >= MAX_SEEDS || seeds.len() + ((z - a) as usize) >= MAX_SEEDS {
                return Err(format!("expected from 1 to {MAX_SEEDS} seeds, found more"));
            }
            seeds.extend(a..=z);
        }
        SeedList::new(seeds)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parsed(s: &str) -> Result<Vec<u64>, String> {
        s.parse::<SeedList>().map(|l| l.seeds().to_vec())
    }

    #[test]
    fn counts_ranges_and_lists_parse() {
        assert_eq!(parsed("3"), Ok(vec![1, 2, 3]));
        assert_eq!(parsed("61..64"), Ok(vec![61, 62, 63, 64]));
        assert_eq!(parsed("9,2..3,5"), Ok(vec![2, 3, 5, 9]));
        assert_eq!(parsed("7..7"), Ok(vec![7]));
        assert_eq!(parsed("0..1"), Ok(vec![0, 1]));
    }

    #[test]
    fn bad_seeds_are_refused_with_what_was_expected() {
        for (bad, says) in [
            ("0", "from 1 to 10000 seeds, found 0"),
            ("10001", "found 10001"),
            ("5..2", "A <= B"),
            ("1..3,2", "found 2 twice"),
            ("x", "found `x`"),
            ("1..", "found ``"),
            ("1..18446744073709551615", "found more"),
            ("", "found ``"),
        ] {
            let e = parsed(bad).unwrap_err();
            assert!(e.contains(says), "{bad}: {e}");
        }
    }

    #[test]
    fn the_spelling_is_canonical() {
        for (given, spelled) in [
            ("30", "30"),
            ("1..30", "30"),
            ("61..90", "61..90"),
            ("3,1,2", "3"),
            ("1..3,5,7..8", "1..3,5,7..8"),
            ("4", "4"),
        ] {
            let list: SeedList = given.parse().unwrap();
            assert_eq!(list.to_string(), spelled, "{given}");
            assert_eq!(spelled.parse::<SeedList>().unwrap(), list);
        }
    }
}

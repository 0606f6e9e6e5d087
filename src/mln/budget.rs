//! A time budget for the engine's long loops: MC-SAT's samples, weight learning's
//! iterations and structure learning's candidates. A run without one is a function of
//! its inputs and seed alone; a run with one stops where the budget runs out, so that how
//! far it got depends on the machine, and it says how far (`Progress`).

use std::time::{Duration, Instant};

/// When a run must stop, if ever.
#[derive(Debug, Clone, Copy, Default)]
pub struct Budget {
    /// The moment it runs out (None: never).
    deadline: Option<Instant>,
    /// The seconds it was given, for the message that says where a run stopped.
    seconds: f64,
}

impl Budget {
    /// No limit: the run goes on until it ends by itself.
    pub fn unlimited() -> Budget {
        Budget::default()
    }

    /// `seconds` from now. A budget too long to be represented is no limit (the run ends
    /// by itself long before); a negative or non-finite one has run out at once.
    pub fn seconds(seconds: f64) -> Budget {
        let deadline = match Duration::try_from_secs_f64(seconds) {
            Ok(d) => Instant::now().checked_add(d),
            Err(_) if seconds.is_nan() || seconds < 0.0 => Some(Instant::now()),
            Err(_) => None,
        };
        Budget { deadline, seconds }
    }

    /// Whether the budget has run out.
    pub fn expired(&self) -> bool {
        self.deadline.is_some_and(|d| Instant::now() >= d)
    }

    /// The seconds given, None for no limit.
    pub fn given(&self) -> Option<f64> {
        self.deadline.map(|_| self.seconds)
    }
}

/// How far a run got: `done` of at most `planned` units (`unit`: "samples",
/// "iterations", "rounds"), and whether the budget stopped it before it ended by itself.
#[derive(Debug, Clone, PartialEq)]
pub struct Progress {
    pub done: usize,
    pub planned: usize,
    pub unit: &'static str,
    pub stopped: bool,
    /// What else a reader needs to know of where it stopped (the burn-in of MC-SAT, the
    /// candidates of a structure search's round), or empty.
    pub detail: String,
}

impl Progress {
    /// A run that ended by itself after `done` of `planned` units.
    pub(crate) fn finished(done: usize, planned: usize, unit: &'static str) -> Progress {
        Progress {
            done,
            planned,
            unit,
            stopped: false,
            detail: String::new(),
        }
    }

    /// `done of planned unit` and the detail, for the line that says where a run stopped.
    pub fn describe(&self) -> String {
        let at_most = if self.unit == "samples" {
            ""
        } else {
            "at most "
        };
        let mut s = format!("{} of {at_most}{} {}", self.done, self.planned, self.unit);
        if !self.detail.is_empty() {
            s.push_str(&format!(" ({})", self.detail));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn budgets_at_the_edges() {
        assert!(!Budget::unlimited().expired());
        assert_eq!(Budget::unlimited().given(), None);
        // past what an Instant can hold: no limit, and no panic
        assert!(!Budget::seconds(1e300).expired());
        assert!(!Budget::seconds(f64::INFINITY).expired());
        assert!(Budget::seconds(-1.0).expired());
        assert!(Budget::seconds(0.0).expired());
        assert!(!Budget::seconds(3600.0).expired());
        assert_eq!(Budget::seconds(2.5).given(), Some(2.5));
    }

    #[test]
    fn progress_says_where_it_stopped() {
        let mut p = Progress::finished(3, 50, "iterations");
        p.stopped = true;
        assert_eq!(p.describe(), "3 of at most 50 iterations");
        p.detail = "its burn-in done".into();
        p.unit = "samples";
        assert_eq!(p.describe(), "3 of 50 samples (its burn-in done)");
    }
}

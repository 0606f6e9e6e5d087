//! The limits that keep a public server up: how long a connection may take to log in,
//! how many may be logging in at once (OpenSSH's MaxStartups, with its random early drop),
//! how large the log grows, when an unattended session slows down; and the process's
//! descriptor limit, raised at start, below which every budget is sized.

use std::time::Duration;

/// `sorter serve`'s limits on connections, the log and sessions (flattened into its flags).
#[derive(clap::Args, Clone, Debug)]
pub struct Limits {
    /// Seconds a connection has to log in and open a terminal; after them it is dropped,
    /// whatever it sends.
    #[arg(long, default_value_t = 30, value_parser = seconds)]
    pub login_grace: u64,
    /// Connections not yet in a session: START:RATE:FULL (OpenSSH's MaxStartups). From
    /// START on, a new one is dropped with a chance of RATE% growing to 100% at FULL.
    #[arg(long, default_value = "10:30:100", value_parser = MaxStartups::parse)]
    pub max_startups: MaxStartups,
    /// Connections not yet in a session from one address at most.
    #[arg(long, default_value_t = 2, value_parser = count)]
    pub max_startups_per_address: usize,
    /// The log's size at which it is renamed to LOG.1 (replacing the old one) and begun
    /// afresh.
    #[arg(long, default_value_t = 10_000_000, value_parser = log_bytes)]
    pub log_max_bytes: u64,
    /// Seconds without a key after which a session is unattended: it slows to the app's
    /// default speed and stops fast-forwarding.
    #[arg(long, default_value_t = 60, value_parser = seconds)]
    pub unattended: u64,
    /// The cores the sessions share (a number like 1.5; default: the machine's). Each
    /// address with a session may use an equal part of them, however many sessions it has.
    #[arg(long, value_parser = cores)]
    pub cpu_cores: Option<f64>,
    /// Bytes of history and replays each visitor's session keeps at most, and of each of
    /// its Q-tables (a number, or with K, M or G for KiB, MiB, GiB): beyond them its
    /// oldest replays are dropped and its least updated states forgotten.
    #[arg(long, default_value = "16M", value_parser = size)]
    pub max_session_memory: usize,
}

impl Default for Limits {
    fn default() -> Limits {
        Limits {
            login_grace: 30,
            max_startups: MaxStartups {
                start: 10,
                rate: 30,
                full: 100,
            },
            max_startups_per_address: 2,
            log_max_bytes: 10_000_000,
            unattended: 60,
            cpu_cores: None,
            max_session_memory: DEFAULT_SESSION_MEMORY,
        }
    }
}

impl Limits {
    pub fn login_grace(&self) -> Duration {
        Duration::from_secs(self.login_grace)
    }

    pub fn unattended(&self) -> Duration {
        Duration::from_secs(self.unattended)
    }
}

/// Each visitor's bound on history and replays (`--max-session-memory`): 16 MiB, so that
/// the 16 sessions the server admits by default hold 256 MiB of them at most.
pub const DEFAULT_SESSION_MEMORY: usize = 16 << 20;

/// The longest time limit taken (a week): longer ones would overflow the clock.
const MAX_SECONDS: u64 = 7 * 24 * 3600;

fn whole(s: &str) -> Result<u64, String> {
    s.parse().map_err(|_| {
        format!(
            "expected a whole number (1, 2, 3, ...), found `{}`",
            crate::escape::escape_controls(s)
        )
    })
}

fn seconds(s: &str) -> Result<u64, String> {
    match whole(s)? {
        0 => Err("expected at least 1 second".into()),
        n if n > MAX_SECONDS => Err(format!("expected at most {MAX_SECONDS} seconds (a week)")),
        n => Ok(n),
    }
}

fn cores(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && (0.01..=4096.0).contains(&x) => Ok(x),
        _ => Err(format!(
            "expected a number of cores from 0.01 to 4096 (like 1 or 1.5), found `{}`",
            crate::escape::escape_controls(s)
        )),
    }
}

fn count(s: &str) -> Result<usize, String> {
    match whole(s)? {
        0 => Err("expected at least 1".into()),
        n => usize::try_from(n).map_err(|_| "too large".to_string()),
    }
}

/// A size in bytes, or in KiB, MiB or GiB with K, M or G after it; at least 64 KiB (a few
/// episodes' replays).
fn size(s: &str) -> Result<usize, String> {
    let (digits, unit) = match s.strip_suffix(['K', 'M', 'G']) {
        Some(d) => (d, &s[d.len()..]),
        None => (s, ""),
    };
    let shift = match unit {
        "K" => 10,
        "M" => 20,
        "G" => 30,
        _ => 0,
    };
    let bytes = whole(digits)
        .ok()
        .and_then(|n| n.checked_mul(1 << shift))
        .and_then(|n| usize::try_from(n).ok())
        .ok_or_else(|| {
            format!(
                "expected a size in bytes, or with K, M or G (16M), found `{}`",
                crate::escape::escape_controls(s)
            )
        })?;
    if bytes < 64 << 10 {
        return Err(format!("expected at least 64K, found `{s}`"));
    }
    Ok(bytes)
}

/// At least a few lines fit in a log before it rotates.
fn log_bytes(s: &str) -> Result<u64, String> {
    match whole(s)? {
        n if n < 4096 => Err(format!("expected at least 4096 bytes, found {n}")),
        n => Ok(n),
    }
}

/// OpenSSH's MaxStartups: below `start` connections logging in, a new one is let in; from
/// `start` on it is dropped with the chance `rate`% rising linearly to 100% at `full`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MaxStartups {
    pub start: usize,
    pub rate: u32,
    pub full: usize,
}

impl MaxStartups {
    pub fn parse(s: &str) -> Result<MaxStartups, String> {
        let shown = crate::escape::escape_controls(s);
        let parts: Vec<&str> = s.split(':').collect();
        let [start, rate, full] = parts[..] else {
            return Err(format!(
                "expected START:RATE:FULL (e.g. 10:30:100), found `{shown}`"
            ));
        };
        let number = |p: &str| {
            p.parse::<usize>()
                .map_err(|_| format!("expected START:RATE:FULL of whole numbers, found `{shown}`"))
        };
        let (start, rate, full) = (number(start)?, number(rate)?, number(full)?);
        if start == 0 || start > full {
            return Err(format!("expected 1 <= START <= FULL, found `{shown}`"));
        }
        if rate > 100 {
            return Err(format!(
                "expected RATE at most 100 (a percentage), found `{shown}`"
            ));
        }
        Ok(MaxStartups {
            start,
            rate: rate as u32,
            full,
        })
    }

    /// The chance in percent that a new connection is dropped when `pending` connections
    /// are logging in (OpenSSH's `drop_connection`).
    pub fn drop_percent(&self, pending: usize) -> f64 {
        if pending < self.start {
            return 0.0;
        }
        if pending >= self.full {
            return 100.0;
        }
        let rate = f64::from(self.rate);
        rate + (100.0 - rate) * (pending - self.start) as f64 / (self.full - self.start) as f64
    }
}

/// Descriptors kept for what is not a connection: the runtime, the log, the files a
/// session writes, the standard streams.
pub const RESERVED_DESCRIPTORS: u64 = 32;

/// The process's descriptor limit: the soft one raised to the hard one where it may.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Descriptors {
    pub soft: u64,
    pub hard: u64,
}

impl Descriptors {
    /// Raises the soft limit on open files towards the hard one and says what it is now.
    pub fn raise() -> std::io::Result<Descriptors> {
        let mut limit = libc::rlimit {
            rlim_cur: 0,
            rlim_max: 0,
        };
        // SAFETY: getrlimit writes into the struct given, which lives for the call.
        if unsafe { libc::getrlimit(libc::RLIMIT_NOFILE, &mut limit) } != 0 {
            return Err(std::io::Error::last_os_error());
        }
        // an unlimited hard limit is taken as a large number of descriptors, not infinity
        let wanted = limit.rlim_max.min(1 << 20);
        if limit.rlim_cur < wanted {
            let raised = libc::rlimit {
                rlim_cur: wanted,
                rlim_max: limit.rlim_max,
            };
            // SAFETY: setrlimit reads the struct given, which lives for the call.
            if unsafe { libc::setrlimit(libc::RLIMIT_NOFILE, &raised) } == 0 {
                limit.rlim_cur = wanted;
            }
        }
        Ok(Descriptors {
            soft: limit.rlim_cur,
            hard: limit.rlim_max,
        })
    }

    /// Connections open at once at most: what the caps allow, within the descriptors
    /// left once the reserve is set aside (each connection holds one).
    pub fn connection_budget(&self, wanted: usize) -> usize {
        let room = self.soft.saturating_sub(RESERVED_DESCRIPTORS);
        wanted.min(usize::try_from(room).unwrap_or(usize::MAX))
    }
}

/// Files and folders the server makes are its own only (logs, saves, their folders):
/// mode 0600 and 0700, whoever else shares the machine.
pub fn private_files() {
    // SAFETY: umask only sets the process's file mode mask and cannot fail.
    unsafe {
        libc::umask(0o077);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serve_max_startups_reads_and_drops_as_openssh() {
        let m = MaxStartups::parse("10:30:100").unwrap();
        assert_eq!(m.drop_percent(0), 0.0);
        assert_eq!(m.drop_percent(9), 0.0);
        assert_eq!(m.drop_percent(10), 30.0);
        assert_eq!(m.drop_percent(55), 65.0);
        assert_eq!(m.drop_percent(100), 100.0);
        assert_eq!(m.drop_percent(500), 100.0);
        let steep = MaxStartups::parse("4:100:4").unwrap();
        assert_eq!((steep.drop_percent(3), steep.drop_percent(4)), (0.0, 100.0));
        for bad in [
            "10:30",
            "0:30:100",
            "20:30:10",
            "10:101:100",
            "a:b:c",
            "10:30:100:1",
        ] {
            assert!(MaxStartups::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn serve_session_memory_reads_sizes_with_their_units() {
        assert_eq!(size("16M"), Ok(16 << 20));
        assert_eq!(size("65536"), Ok(64 << 10));
        assert_eq!(size("2G"), Ok(2 << 30));
        assert_eq!(size("64K"), Ok(64 << 10));
        for bad in ["", "M", "16 M", "16MB", "-1M", "1K", "99999999999G"] {
            assert!(size(bad).is_err(), "{bad}");
        }
        assert_eq!(Limits::default().max_session_memory, DEFAULT_SESSION_MEMORY);
    }

    #[test]
    fn serve_budgets_stay_below_the_descriptor_limit() {
        let d = Descriptors {
            soft: 1024,
            hard: 1024,
        };
        assert_eq!(d.connection_budget(116), 116);
        assert_eq!(
            d.connection_budget(5000),
            1024 - RESERVED_DESCRIPTORS as usize
        );
        let tiny = Descriptors { soft: 20, hard: 20 };
        assert_eq!(tiny.connection_budget(116), 0);
        let raised = Descriptors::raise().unwrap();
        assert!(raised.soft == raised.hard.min(1 << 20), "{raised:?}");
    }
}

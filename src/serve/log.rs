//! The connection log: one line per event (a login, a session's start and end with how
//! long it lasted and why it ended), each stamped with the UTC time, appended to a file
//! readable by the server's owner only and never shown to a visitor. It stays bounded
//! whatever the clients do: what they chose (a user name, a command) is cut to
//! [`CLIENT_TEXT`] characters and escaped; the lines about connections that are not in a
//! session (refusals, closes before a login) collapse per address to the first of each
//! kind in an interval and a count of the rest; and the file is renamed to `LOG.1` once it
//! passes its size, one old file kept.

use std::collections::HashMap;
use std::io::Write;
use std::net::IpAddr;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// Characters of client text (a user name, a command, a TERM) a line keeps.
pub const CLIENT_TEXT: usize = 64;
/// How long the lines of one kind from one address collapse into a count.
pub const COLLAPSE: Duration = Duration::from_secs(60);
/// Lines of one kind from one address written in an interval before the rest are only
/// counted: a visitor who mistypes a key twice sees each attempt in the log, a loop of
/// refusals costs a few lines a minute.
pub const WRITTEN: u64 = 4;
/// Addresses whose collapsed lines are counted apart at most; past them the rest share one
/// count, so that many addresses cannot grow the server's memory.
const ADDRESSES: usize = 4096;

pub struct Log {
    path: PathBuf,
    max_bytes: u64,
    file: Mutex<Open>,
    collapsed: Mutex<HashMap<(Option<IpAddr>, &'static str), Collapsed>>,
}

struct Open {
    file: std::fs::File,
    bytes: u64,
}

/// The lines of one kind from one address in the current interval.
struct Collapsed {
    since: Instant,
    /// Lines written in this interval.
    written: u64,
    /// Lines counted and not written.
    more: u64,
}

impl Log {
    /// Appends to `path` (made, with its folder, if missing), renamed to `path.1` once it
    /// holds `max_bytes`. The file is made readable by its owner only, and an old one is
    /// made so too.
    pub fn open(path: &Path, max_bytes: u64) -> std::io::Result<Log> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)?;
        }
        let file = append(path)?;
        let bytes = file.metadata()?.len();
        Ok(Log {
            path: path.to_path_buf(),
            max_bytes,
            file: Mutex::new(Open { file, bytes }),
            collapsed: Mutex::new(HashMap::new()),
        })
    }

    /// Writes one line: the time, then `text` with its control characters escaped.
    pub fn line(&self, text: &str) {
        let line = format!("{} {}\n", utc_now(), crate::escape::escape_controls(text));
        let mut open = self.file.lock().unwrap_or_else(|p| p.into_inner());
        if open.bytes > 0 && open.bytes + line.len() as u64 > self.max_bytes {
            self.rotate(&mut open);
        }
        if open.file.write_all(line.as_bytes()).is_ok() {
            open.bytes += line.len() as u64;
        }
    }

    /// The log is renamed to `LOG.1` (the old one goes) and begun afresh; when that fails
    /// the lines go on into the same file.
    fn rotate(&self, open: &mut Open) {
        let mut old = self.path.clone().into_os_string();
        old.push(".1");
        if std::fs::rename(&self.path, &old).is_err() {
            return;
        }
        if let Ok(file) = append(&self.path) {
            *open = Open { file, bytes: 0 };
        }
    }

    /// A line about a connection from `ip` that is not in a session: written when it is
    /// among the first [`WRITTEN`] of its `kind` from that address in the interval, else
    /// counted (the count is written by [`Log::flush`]).
    pub fn collapsed(&self, ip: IpAddr, kind: &'static str, text: &str) {
        {
            let mut collapsed = self.collapsed.lock().unwrap_or_else(|p| p.into_inner());
            let crowded = collapsed.len() >= ADDRESSES;
            let key = match crowded && !collapsed.contains_key(&(Some(ip), kind)) {
                true => (None, kind),
                false => (Some(ip), kind),
            };
            let now = Instant::now();
            match collapsed.get_mut(&key) {
                Some(c) if now.duration_since(c.since) < COLLAPSE => {
                    if c.written >= WRITTEN {
                        c.more += 1;
                        return;
                    }
                    c.written += 1;
                }
                _ => {
                    let fresh = Collapsed {
                        since: now,
                        written: 1,
                        more: 0,
                    };
                    if let Some(old) = collapsed.insert(key, fresh) {
                        drop(collapsed);
                        self.count_line(key, &old);
                    }
                }
            }
        }
        self.line(text);
    }

    /// Writes the counts of the intervals that are over and forgets them (called every
    /// few seconds, and at the end with `all`).
    pub fn flush(&self, all: bool) {
        let now = Instant::now();
        let over: Vec<_> = {
            let mut collapsed = self.collapsed.lock().unwrap_or_else(|p| p.into_inner());
            let keys: Vec<_> = collapsed
                .iter()
                .filter(|(_, c)| all || now.duration_since(c.since) >= COLLAPSE)
                .map(|(k, _)| *k)
                .collect();
            keys.into_iter()
                .filter_map(|k| collapsed.remove(&k).map(|c| (k, c)))
                .collect()
        };
        for (key, c) in over {
            self.count_line(key, &c);
        }
    }

    fn count_line(&self, (ip, kind): (Option<IpAddr>, &'static str), c: &Collapsed) {
        if c.more == 0 {
            return;
        }
        let from = ip.map_or("other addresses".to_string(), |ip| ip.to_string());
        self.line(&format!(
            "{} more {kind} from {from} in {:.0} s",
            c.more,
            c.since.elapsed().as_secs_f64()
        ));
    }
}

fn append(path: &Path) -> std::io::Result<std::fs::File> {
    let mut options = std::fs::OpenOptions::new();
    options.create(true).append(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::{OpenOptionsExt, PermissionsExt};
        options.mode(0o600);
        let file = options.open(path)?;
        file.set_permissions(std::fs::Permissions::from_mode(0o600))?;
        Ok(file)
    }
    #[cfg(not(unix))]
    options.open(path)
}

/// Text a client chose, for a log line: at most [`CLIENT_TEXT`] characters (with how many
/// more there were), its control characters escaped.
pub fn client_text(text: &str) -> String {
    let count = text.chars().count();
    let kept: String = text.chars().take(CLIENT_TEXT).collect();
    let kept = crate::escape::escape_controls(&kept).into_owned();
    if count > CLIENT_TEXT {
        format!("{kept}... ({} more characters)", count - CLIENT_TEXT)
    } else {
        kept
    }
}

/// The time now as `2026-12-19T20:50:01.123Z`.
pub fn utc_now() -> String {
    let now = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap_or_default();
    utc(now.as_secs(), now.subsec_millis())
}

/// Seconds since the epoch as a UTC date and time (the civil calendar from the day count).
pub fn utc(secs: u64, millis: u32) -> String {
    let days = (secs / 86_400) as i64;
    let rest = secs % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}.{millis:03}Z",
        rest / 3600,
        rest / 60 % 60,
        rest % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str) -> PathBuf {
        let path =
            std::env::temp_dir().join(format!("sorter-log-{name}-{}.log", std::process::id()));
        let _ = std::fs::remove_file(&path);
        path
    }

    #[test]
    fn serve_log_times_are_utc() {
        assert_eq!(utc(0, 0), "1970-01-01T00:00:00.000Z");
        assert_eq!(utc(951_782_400, 5), "2000-02-29T00:00:00.005Z");
        assert_eq!(utc(1_797_713_401, 0), "2026-12-19T20:50:01.000Z");
    }

    #[test]
    fn serve_log_lines_are_escaped_and_private() {
        let path = temp("escaped");
        let log = Log::open(&path, 1 << 20).unwrap();
        log.line("session of \x1b[2Jmallory");
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().count(), 1);
        assert!(!text.contains('\x1b'), "{text}");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&path).unwrap().permissions().mode();
            assert_eq!(mode & 0o777, 0o600);
        }
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn serve_client_text_is_cut_and_escaped() {
        assert_eq!(client_text("demo"), "demo");
        let long = "x".repeat(30_000);
        assert_eq!(
            client_text(&long),
            format!("{}... (29936 more characters)", "x".repeat(64))
        );
        assert_eq!(client_text("a\nb"), "a\\nb");
    }

    #[test]
    fn serve_log_rotates_at_its_size_keeping_one_old_file() {
        let path = temp("rotate");
        let old = PathBuf::from(format!("{}.1", path.display()));
        let _ = std::fs::remove_file(&old);
        let log = Log::open(&path, 4096).unwrap();
        for i in 0..1000 {
            log.line(&format!("line {i:04} {}", "y".repeat(40)));
        }
        let now = std::fs::metadata(&path).unwrap().len();
        let kept = std::fs::metadata(&old).unwrap().len();
        assert!(now <= 4096 && kept <= 4096, "{now} {kept}");
        let last = std::fs::read_to_string(&path).unwrap();
        assert!(last.contains("line 0999"), "{last}");
        let _ = std::fs::remove_file(&path);
        let _ = std::fs::remove_file(&old);
    }

    #[test]
    fn serve_refusals_from_one_address_collapse_into_a_count() {
        let path = temp("collapse");
        let log = Log::open(&path, 1 << 20).unwrap();
        let (a, b): (IpAddr, IpAddr) = ("127.0.0.2".parse().unwrap(), "127.0.0.3".parse().unwrap());
        for _ in 0..500 {
            log.collapsed(a, "refused keys", "refused key from 127.0.0.2");
        }
        log.collapsed(b, "refused keys", "refused key from 127.0.0.3");
        log.collapsed(a, "closes", "closed from 127.0.0.2");
        log.flush(true);
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().count(), WRITTEN as usize + 3, "{text}");
        let more = format!("{} more refused keys from 127.0.0.2 in 0 s", 500 - WRITTEN);
        assert!(text.contains(&more), "{text}");
        let _ = std::fs::remove_file(&path);
    }
}

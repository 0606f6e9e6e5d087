//! The connection log: one line per event (a connection, a refusal, a session's start and
//! end with how long it lasted and why it ended), each stamped with the UTC time, appended
//! to a file and never shown to a visitor.

use std::io::Write;
use std::path::Path;
use std::sync::Mutex;
use std::time::{SystemTime, UNIX_EPOCH};

pub struct Log {
    file: Mutex<std::fs::File>,
}

impl Log {
    /// Appends to `path` (made, with its folder, if missing).
    pub fn open(path: &Path) -> std::io::Result<Log> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)?;
        }
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)?;
        Ok(Log {
            file: Mutex::new(file),
        })
    }

    /// Writes one line: the time, then `text` with its control characters escaped (a user
    /// name is the visitor's to choose).
    pub fn line(&self, text: &str) {
        let text = crate::escape::escape_controls(text);
        let mut file = self.file.lock().unwrap_or_else(|p| p.into_inner());
        let _ = writeln!(file, "{} {text}", utc_now());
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

    #[test]
    fn serve_log_times_are_utc() {
        assert_eq!(utc(0, 0), "1970-01-01T00:00:00.000Z");
        assert_eq!(utc(951_782_400, 5), "2000-02-29T00:00:00.005Z");
        assert_eq!(utc(1_797_713_401, 0), "2026-12-19T20:50:01.000Z");
    }

    #[test]
    fn serve_log_lines_are_escaped() {
        let path = std::env::temp_dir().join(format!("sorter-log-{}.log", std::process::id()));
        let _ = std::fs::remove_file(&path);
        let log = Log::open(&path).unwrap();
        log.line("session of \x1b[2Jmallory");
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().count(), 1);
        assert!(!text.contains('\x1b'), "{text}");
        let _ = std::fs::remove_file(&path);
    }
}

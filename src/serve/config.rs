//! What `sorter serve` was asked for, and the files it reads before it listens: the host
//! key (made once and kept, mode 0600, so that clients see the same fingerprint every
//! time) and the authorized keys.

use crate::tui::Options;
use russh::keys::ssh_key::{self, HashAlg, LineEnding, PrivateKey, PublicKey};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Where the host key is kept when `--host-key` is not given.
pub const DEFAULT_HOST_KEY: &str = "saves/serve/host_key";
/// The default listening address: loopback only.
pub const DEFAULT_LISTEN: &str = "127.0.0.1:2222";

/// Why the server could not start or run.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error("{}: cannot read the host key: {error}", path.display())]
    ReadHostKey { path: PathBuf, error: String },
    #[error("{}: cannot write the host key: {error}", path.display())]
    WriteHostKey {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("{}: cannot read the authorized keys: {error}", path.display())]
    AuthorizedKeys { path: PathBuf, error: String },
    #[error(
        "no --authorized-keys FILE given: name the keys that may connect, or --open to let anyone in"
    )]
    NoAccess,
    #[error(
        "--share needs --share-keys FILE (the keys that may watch) or --share-open to let anyone watch"
    )]
    NoAudience,
    #[error("{}: cannot open the log: {error}", path.display())]
    Log {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("cannot listen on {addr}: {error}")]
    Listen {
        addr: SocketAddr,
        error: std::io::Error,
    },
    #[error("cannot start the server: {0}")]
    Runtime(std::io::Error),
    #[error("the limit on open files ({0}) leaves no room for connections: raise it (ulimit -n)")]
    Descriptors(u64),
}

/// `sorter serve`'s flags, checked.
#[derive(Clone, Debug)]
pub struct ServeConfig {
    pub listen: SocketAddr,
    pub host_key: PathBuf,
    /// The keys that may connect; `None` with `open`.
    pub authorized_keys: Option<PathBuf>,
    /// Anyone may connect, with any key or none.
    pub open: bool,
    pub max_sessions: usize,
    pub max_per_address: usize,
    pub idle_timeout: Duration,
    /// The connection log; beside the host key when not given.
    pub log: Option<PathBuf>,
    /// Where every visitor's folder of saves goes (`saves`).
    pub saves: PathBuf,
    /// How a new visitor's session starts (room, teacher, seed, episodes).
    pub app: Options,
    /// How long a refused login waits before the answer.
    pub auth_delay: Duration,
    /// The login grace, the caps on connections logging in, the log's size, when a
    /// session is unattended.
    pub limits: crate::serve::Limits,
    /// Whether one visitor presents to watchers, and who may watch.
    pub audience: Audience,
    /// `sorter tui --share`: the server only shows the local app's screen to watchers
    /// and opens no session of its own.
    pub screen_only: bool,
}

/// `sorter serve --present`: one visitor presents and others watch their robot.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct Audience {
    /// One visitor presents: the first to open a session (with any name but `watch`)
    /// while no one presents. Anyone who logs in as `watch` (with a key of the
    /// authorized or the audience keys, or any with --open) watches the presenter's
    /// robot, read-only, at their own window's size.
    #[arg(long)]
    pub present: bool,
    /// Keys that may log in as `watch` (OpenSSH's authorized_keys format), beside the
    /// authorized keys.
    #[arg(long, requires = "present")]
    pub audience_keys: Option<PathBuf>,
    /// Watchers at once at most (they do not take the visitors' places).
    #[arg(long, default_value_t = 100, requires = "present", value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub max_watchers: u32,
}

/// The user name a watcher logs in with.
pub const WATCHER: &str = "watch";

impl ServeConfig {
    /// The defaults: loopback port 2222, 16 sessions, 4 per address, 10 minutes idle.
    pub fn defaults() -> ServeConfig {
        ServeConfig {
            listen: DEFAULT_LISTEN.parse().expect("a valid address"),
            host_key: PathBuf::from(DEFAULT_HOST_KEY),
            authorized_keys: None,
            open: false,
            max_sessions: 16,
            max_per_address: 4,
            idle_timeout: Duration::from_secs(600),
            log: None,
            saves: PathBuf::from(crate::save::SAVES_DIR),
            app: Options::defaults(),
            auth_delay: Duration::from_secs(1),
            limits: crate::serve::Limits::default(),
            audience: Audience {
                present: false,
                audience_keys: None,
                max_watchers: 100,
            },
            screen_only: false,
        }
    }

    /// The log's path: `--log`, else `serve.log` beside the host key.
    pub fn log_path(&self) -> PathBuf {
        self.log.clone().unwrap_or_else(|| {
            self.host_key
                .parent()
                .unwrap_or(Path::new("."))
                .join("serve.log")
        })
    }
}

/// The host key at `path`, made (ed25519) and written there first if there is none.
pub fn host_key(path: &Path) -> Result<PrivateKey, ServeError> {
    match std::fs::read_to_string(path) {
        Ok(text) => {
            PrivateKey::from_openssh(text.trim_end()).map_err(|e| ServeError::ReadHostKey {
                path: path.to_path_buf(),
                error: e.to_string(),
            })
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let key = new_host_key().map_err(|error| ServeError::WriteHostKey {
                path: path.to_path_buf(),
                error,
            })?;
            let text = key
                .to_openssh(LineEnding::LF)
                .map_err(|e| ServeError::WriteHostKey {
                    path: path.to_path_buf(),
                    error: std::io::Error::other(e.to_string()),
                })?;
            write_private(path, text.as_bytes()).map_err(|error| ServeError::WriteHostKey {
                path: path.to_path_buf(),
                error,
            })?;
            Ok(key)
        }
        Err(e) => Err(ServeError::ReadHostKey {
            path: path.to_path_buf(),
            error: e.to_string(),
        }),
    }
}

/// A new ed25519 key from the system's random source.
fn new_host_key() -> std::io::Result<PrivateKey> {
    use std::io::Read;
    let mut seed = [0u8; 32];
    std::fs::File::open("/dev/urandom")?.read_exact(&mut seed)?;
    let pair = ssh_key::private::Ed25519Keypair::from_seed(&seed);
    Ok(PrivateKey::from(pair))
}

/// Writes `bytes` to `path`, in a folder made if need be, readable by the owner only.
fn write_private(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    crate::files::write_private(path, bytes).map_err(|e| std::io::Error::other(e.to_string()))
}

/// The public keys an OpenSSH `authorized_keys` file lists (options before a key are
/// read and ignored).
pub fn authorized_keys(path: &Path) -> Result<Vec<PublicKey>, ServeError> {
    let fail = |error: String| ServeError::AuthorizedKeys {
        path: path.to_path_buf(),
        error,
    };
    let text = std::fs::read_to_string(path).map_err(|e| fail(e.to_string()))?;
    let mut keys = Vec::new();
    for (n, entry) in ssh_key::AuthorizedKeys::new(&text).enumerate() {
        let entry = entry.map_err(|e| fail(format!("entry {}: {e}", n + 1)))?;
        keys.push(entry.public_key().clone());
    }
    if keys.is_empty() {
        return Err(fail("it lists no key".into()));
    }
    Ok(keys)
}

/// A key's fingerprint as OpenSSH shows it: `SHA256:...`.
pub fn fingerprint(key: &PublicKey) -> String {
    key.fingerprint(HashAlg::Sha256).to_string()
}

/// The name of a visitor's folder of saves: the user name cut down to letters, digits,
/// `-` and `_` (at most 32, `visitor` when nothing is left), then the first 16 hex digits
/// of the key's SHA-256 fingerprint, so that two visitors never share a folder and a name
/// can never climb out of `saves/`. Without a key (`--open` and no key), `anon` and a
/// number unique to the connection.
pub fn folder_name(user: &str, key: Option<&PublicKey>, connection: u64) -> String {
    let mut name: String = user
        .chars()
        .filter(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_'))
        .take(32)
        .collect();
    if name.is_empty() || name.starts_with('-') {
        name = format!("visitor{name}");
    }
    match key {
        Some(k) => {
            let fp = k.fingerprint(HashAlg::Sha256);
            let hex: String = fp.as_bytes()[..8]
                .iter()
                .map(|b| format!("{b:02x}"))
                .collect();
            format!("{name}-{hex}")
        }
        None => format!("{name}-anon{connection}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serve_host_key_is_made_once_and_kept_private() {
        let dir = std::env::temp_dir().join(format!("sorter-hostkey-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let path = dir.join("serve/host_key");
        let first = host_key(&path).unwrap();
        let again = host_key(&path).unwrap();
        assert_eq!(
            fingerprint(first.public_key()),
            fingerprint(again.public_key())
        );
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&path).unwrap().permissions().mode();
            assert_eq!(mode & 0o777, 0o600);
        }
        std::fs::write(&path, "not a key").unwrap();
        assert!(matches!(
            host_key(&path),
            Err(ServeError::ReadHostKey { .. })
        ));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn serve_folder_names_stay_in_saves() {
        let key = new_host_key().unwrap();
        let pk = key.public_key();
        for user in [
            "../../etc",
            "a/b",
            "..",
            "",
            "-rf",
            "démo",
            "x".repeat(100).as_str(),
        ] {
            let name = folder_name(user, Some(pk), 1);
            assert!(
                name.chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_')),
                "{name}"
            );
            assert!(!name.starts_with('-') && !name.starts_with('.'));
            assert!(name.len() <= 32 + 1 + 16 + 7);
        }
        assert!(folder_name("demo", Some(pk), 1).starts_with("demo-"));
        let other = new_host_key().unwrap();
        assert_ne!(
            folder_name("demo", Some(pk), 1),
            folder_name("demo", Some(other.public_key()), 1)
        );
        assert_eq!(folder_name("demo", None, 7), "demo-anon7");
    }
}

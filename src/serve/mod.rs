//! `sorter serve`: the app as an SSH server, a private session for every visitor
//! (russh, with the ring crypto backend). Each connection that opens a terminal gets an
//! app of its own ([`session`]), driven by the same loop as the local app; its saves go to
//! a folder of its own under `saves/`. Only the keys of the authorized-keys file get in,
//! unless `--open`; refused logins are delayed; the sessions, and the sessions from one
//! address, are capped; an idle session is closed; no shell, command, subsystem, X11, agent
//! or port forwarding is ever offered. Every connection is logged ([`log`]); SIGTERM ends
//! every session with a goodbye line (each autosaved) and the server exits.
//!
//! Before a login a connection is cheap and short: the accept loop never stops and closes
//! a connection over a cap at once (`listen`), with the caps sized below the descriptor
//! limit and OpenSSH's MaxStartups and LoginGraceTime as the model ([`limits`]); the
//! handler of each connection (`connection`) logs what the client chose cut and
//! escaped.

pub mod audience;
pub mod config;

mod connection;
mod frames;
pub mod keys;
pub mod limits;
mod listen;
pub mod log;
mod memory;
pub mod session;
pub mod share;
mod watcher;

pub use config::{ServeConfig, ServeError};
pub use limits::Limits;

use limits::Descriptors;
use listen::{Admission, Caps};
use log::Log;
use rand::SeedableRng;
use russh::keys::{PrivateKey, PublicKey};
use russh::{MethodKind, MethodSet};
use session::{EndReason, ToSession};
use std::collections::HashMap;
use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// How long the server waits at SIGTERM for the sessions to say goodbye.
const STOP_GRACE: Duration = Duration::from_secs(10);
/// How often the log writes the counts of the lines it collapsed.
const LOG_FLUSH: Duration = Duration::from_secs(5);

/// A server with its files read and its address bound, not yet serving.
pub struct Bound {
    listener: std::net::TcpListener,
    shared: Arc<Shared>,
    host_key: PrivateKey,
    descriptors: Descriptors,
}

/// The sessions (or the watchers) running: each one's address, and its input to tell it to
/// end.
type Places = Mutex<HashMap<u64, (IpAddr, std::sync::mpsc::Sender<ToSession>)>>;

/// What every connection shares.
struct Shared {
    config: ServeConfig,
    keys: Vec<PublicKey>,
    log: Arc<Log>,
    sessions: Places,
    /// The watchers (apart from the sessions: they take none of the visitors' places),
    /// told to end at a stop as the sessions are.
    watchers: Places,
    next_connection: AtomicU64,
    /// Sessions whose goodbye is still on its way to the client.
    writers: AtomicUsize,
    /// The connections open, and which new ones are let in.
    admission: Admission,
    stopping: std::sync::atomic::AtomicBool,
    /// The cores, shared fairly between the addresses with a session.
    shares: Arc<share::CpuShares>,
    /// The presenter and the watchers (with `--present`), and the keys that may watch.
    stage: Arc<audience::Stage>,
    audience_keys: Vec<PublicKey>,
}

/// The connections the server wants room for at once: the sessions, the watchers (they
/// hold connections too, apart from the visitors' places) and those logging in.
fn connections_wanted(config: &ServeConfig) -> usize {
    let watchers = if config.audience.present {
        config.audience.max_watchers as usize
    } else {
        0
    };
    config.max_sessions + watchers + config.limits.max_startups.full
}

/// Reads the host key (making it the first time), the authorized keys and the log, raises
/// the descriptor limit and binds the address.
pub fn bind(config: ServeConfig) -> Result<Bound, ServeError> {
    limits::private_files();
    let keys = match (&config.authorized_keys, config.open) {
        (Some(path), _) => config::authorized_keys(path)?,
        (None, true) => Vec::new(),
        (None, false) if config.screen_only && config.audience.audience_keys.is_some() => {
            Vec::new()
        }
        (None, false) if config.screen_only => return Err(ServeError::NoAudience),
        (None, false) => return Err(ServeError::NoAccess),
    };
    let audience_keys = match &config.audience.audience_keys {
        Some(path) => config::authorized_keys(path)?,
        None => Vec::new(),
    };
    let host_key = config::host_key(&config.host_key)?;
    let log_path = config.log_path();
    let log =
        Log::open(&log_path, config.limits.log_max_bytes).map_err(|error| ServeError::Log {
            path: log_path,
            error,
        })?;
    let descriptors = Descriptors::raise().map_err(ServeError::Runtime)?;
    let l = &config.limits;
    let wanted = connections_wanted(&config);
    let connections = descriptors.connection_budget(wanted);
    if connections < 2 {
        return Err(ServeError::Descriptors(descriptors.soft));
    }
    let caps = Caps {
        connections,
        per_address: config.max_per_address + l.max_startups_per_address,
        startups: l.max_startups,
        startups_per_address: l.max_startups_per_address,
    };
    let listener =
        std::net::TcpListener::bind(config.listen).map_err(|error| ServeError::Listen {
            addr: config.listen,
            error,
        })?;
    listener
        .set_nonblocking(true)
        .map_err(ServeError::Runtime)?;
    let rng = rand_chacha::ChaCha8Rng::seed_from_u64(config.app.seed);
    let shares = share::CpuShares::of(config.limits.cpu_cores);
    let shared = Arc::new(Shared {
        config,
        keys,
        log: Arc::new(log),
        sessions: Mutex::new(HashMap::new()),
        watchers: Mutex::new(HashMap::new()),
        next_connection: AtomicU64::new(1),
        writers: AtomicUsize::new(0),
        admission: Admission::new(caps, rng),
        stopping: Default::default(),
        shares,
        stage: audience::Stage::new(),
        audience_keys,
    });
    Ok(Bound {
        listener,
        shared,
        host_key,
        descriptors,
    })
}

impl Bound {
    /// The address it listens on (the port chosen when `--listen` named port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.listener
            .local_addr()
            .unwrap_or(self.shared.config.listen)
    }

    /// The host key's fingerprint, as clients show it.
    pub fn fingerprint(&self) -> String {
        config::fingerprint(self.host_key.public_key())
    }

    pub fn log_path(&self) -> PathBuf {
        self.shared.config.log_path()
    }

    /// The presenter's stage: `sorter tui --share` puts the local app on it.
    pub fn stage(&self) -> Arc<audience::Stage> {
        self.shared.stage.clone()
    }

    /// Serves until SIGTERM or SIGINT, then ends every session (each says goodbye and
    /// autosaves) and returns.
    pub fn run(self) -> Result<(), ServeError> {
        memory::for_serving();
        // kept to the end: a dropped sender would end the serving at once
        let (keep, quit) = tokio::sync::oneshot::channel();
        let result = self.run_until(quit);
        drop(keep);
        result
    }

    /// Serves until SIGTERM, SIGINT or a word (or the end) of `stop`: the local app that
    /// shares its screen quit.
    pub fn run_until(self, quit: tokio::sync::oneshot::Receiver<()>) -> Result<(), ServeError> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .on_thread_park(memory::on_park)
            .enable_all()
            .build()
            .map_err(ServeError::Runtime)?;
        let result = runtime.block_on(self.serve(quit));
        runtime.shutdown_timeout(Duration::from_secs(1));
        result
    }

    async fn serve(self, quit: tokio::sync::oneshot::Receiver<()>) -> Result<(), ServeError> {
        use tokio::signal::unix::{SignalKind, signal};
        let Bound {
            listener,
            shared,
            host_key,
            descriptors,
        } = self;
        let c = &shared.config;
        let addr = listener.local_addr().unwrap_or(c.listen);
        shared.log.line(&format!(
            "listening on {addr}, host key {}, {}",
            config::fingerprint(host_key.public_key()),
            if c.open {
                "warning: --open: anyone who can reach this address gets a session".to_string()
            } else {
                format!("{} authorized keys", shared.keys.len())
            }
        ));
        let caps = shared.admission.caps();
        shared.log.line(&format!(
            "descriptors: {} (hard limit {}); at most {} connections at once, {} from one address, {} logging in from one address, random early drop from {} logging in",
            descriptors.soft,
            descriptors.hard,
            caps.connections,
            caps.per_address,
            caps.startups_per_address,
            caps.startups.start
        ));
        let mut methods = MethodSet::empty();
        methods.push(MethodKind::PublicKey);
        if c.open {
            methods.push(MethodKind::KeyboardInteractive);
        }
        let russh_config = Arc::new(russh::server::Config {
            keys: vec![host_key],
            methods,
            auth_rejection_time: c.auth_delay,
            // OpenSSH asks with `none` first to learn the methods: no wait for that
            auth_rejection_time_initial: Some(Duration::ZERO),
            max_auth_attempts: 6,
            inactivity_timeout: Some(c.idle_timeout + Duration::from_secs(30)),
            nodelay: true,
            ..Default::default()
        });
        let listener = tokio::net::TcpListener::from_std(listener).map_err(ServeError::Runtime)?;
        let mut terminate = signal(SignalKind::terminate()).map_err(ServeError::Runtime)?;
        let mut interrupt = signal(SignalKind::interrupt()).map_err(ServeError::Runtime)?;
        let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
        let accepting = tokio::spawn(listen::accept(
            listener,
            shared.clone(),
            russh_config,
            stop_rx,
        ));
        let log = shared.log.clone();
        let flushing = tokio::spawn(async move {
            loop {
                tokio::time::sleep(LOG_FLUSH).await;
                log.flush(false);
            }
        });
        let signal = tokio::select! {
            _ = terminate.recv() => "SIGTERM",
            _ = interrupt.recv() => "SIGINT",
            _ = quit => "the shared app quit",
        };
        shared.log.line(&format!("{signal}: ending every session"));
        stop(&shared).await;
        let _ = stop_tx.send(true);
        let _ = accepting.await;
        let began = Instant::now();
        while shared.admission.open().0 > 0 && began.elapsed() < Duration::from_secs(2) {
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        flushing.abort();
        shared.log.flush(true);
        shared.log.line("stopped");
        Ok(())
    }
}

/// Tells every session to end and waits (a while at most) until each has said goodbye.
async fn stop(shared: &Shared) {
    shared.stopping.store(true, Ordering::SeqCst);
    for places in [&shared.sessions, &shared.watchers] {
        let places = places.lock().unwrap_or_else(|p| p.into_inner());
        for (_, tx) in places.values() {
            let _ = tx.send(ToSession::Hangup(EndReason::Stopping));
        }
    }
    let began = Instant::now();
    while began.elapsed() < STOP_GRACE {
        let live = shared
            .sessions
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .len();
        if live == 0 && shared.writers.load(Ordering::SeqCst) == 0 {
            return;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// A session's place under the caps (or a watcher's in the list a stop goes through),
/// given back on drop.
struct Slot {
    shared: Arc<Shared>,
    id: u64,
    watcher: bool,
}

impl Drop for Slot {
    fn drop(&mut self) {
        let places = if self.watcher {
            &self.shared.watchers
        } else {
            &self.shared.sessions
        };
        places
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .remove(&self.id);
    }
}

impl Shared {
    /// A place for a new session from `ip`, or the one line that refuses it.
    fn admit(
        self: &Arc<Self>,
        id: u64,
        ip: IpAddr,
        tx: std::sync::mpsc::Sender<ToSession>,
    ) -> Result<Slot, String> {
        let mut sessions = self.sessions.lock().unwrap_or_else(|p| p.into_inner());
        let c = &self.config;
        if self.stopping.load(Ordering::SeqCst) {
            return Err("sorter serve: the server is stopping; try again later".into());
        }
        if sessions.len() >= c.max_sessions {
            return Err(format!(
                "sorter serve: all {} sessions are taken; try again later",
                c.max_sessions
            ));
        }
        let from_ip = sessions.values().filter(|(a, _)| *a == ip).count();
        if from_ip >= c.max_per_address {
            return Err(format!(
                "sorter serve: {from_ip} session{} from your address already, the most allowed",
                if from_ip == 1 { "" } else { "s" }
            ));
        }
        sessions.insert(id, (ip, tx));
        Ok(Slot {
            shared: self.clone(),
            id,
            watcher: false,
        })
    }

    /// A watcher's place in the list a stop goes through; none once the server stops
    /// (checked under the list's lock, so that no watcher slips past a stop).
    fn seat_watcher(
        self: &Arc<Self>,
        id: u64,
        ip: IpAddr,
        tx: std::sync::mpsc::Sender<ToSession>,
    ) -> Option<Slot> {
        let mut watchers = self.watchers.lock().unwrap_or_else(|p| p.into_inner());
        if self.stopping.load(Ordering::SeqCst) {
            return None;
        }
        watchers.insert(id, (ip, tx));
        Some(Slot {
            shared: self.clone(),
            id,
            watcher: true,
        })
    }

    /// Whether `user` may log in with `key`: a visitor with an authorized key (any with
    /// `--open`), a watcher with one of the audience keys as well.
    fn allowed(&self, user: &str, key: &PublicKey) -> bool {
        let known = |keys: &[PublicKey]| keys.iter().any(|k| k.key_data() == key.key_data());
        self.config.open || known(&self.keys) || (self.watching(user) && known(&self.audience_keys))
    }

    /// Whether `user` logs in to watch.
    fn watching(&self, user: &str) -> bool {
        self.config.audience.present && user == config::WATCHER
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serve_watchers_are_counted_in_the_connection_budget() {
        let mut config = ServeConfig::defaults();
        assert_eq!(connections_wanted(&config), 16 + 100);
        config.audience.present = true;
        config.audience.max_watchers = 50;
        assert_eq!(connections_wanted(&config), 16 + 50 + 100);
    }
}

//! `sorter serve`: the app as an SSH server, a private session for every visitor
//! (russh, with the ring crypto backend). Each connection that opens a terminal gets an
//! app of its own ([`session`]), driven by the same loop as the local app; its saves go to
//! a folder of its own under `saves/`. Only the keys of the authorized-keys file get in,
//! unless `--open`; refused logins are delayed; the sessions, and the sessions from one
//! address, are capped; an idle session is closed; no shell, command, subsystem, X11, agent
//! or port forwarding is ever offered. Every connection is logged ([`log`]); SIGTERM ends
//! every session with a goodbye line (each autosaved) and the server exits.

pub mod config;
pub mod keys;
pub mod log;
pub mod session;

pub use config::{ServeConfig, ServeError};

use log::Log;
use russh::keys::{PrivateKey, PublicKey};
use russh::server::{Auth, ChannelOpenHandle, Msg, Server as _, Session};
use russh::{Channel, ChannelId, ChannelWriteHalf, MethodKind, MethodSet};
use session::{EndReason, Pty, ToSession, Visitor};
use std::collections::HashMap;
use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// How long the server waits at SIGTERM for the sessions to say goodbye.
const STOP_GRACE: Duration = Duration::from_secs(10);
/// Connections at once beyond the sessions' caps (visitors still logging in, or refused),
/// in all and from one address: past them a connection is refused before it logs in.
const SPARE_CONNECTIONS: usize = 16;
const SPARE_PER_ADDRESS: usize = 4;
/// Environment variables a client may send (the rest are ignored).
const ENV_KEPT: [&str; 4] = ["COLORTERM", "LANG", "LC_ALL", "LC_CTYPE"];

/// A server with its files read and its address bound, not yet serving.
pub struct Bound {
    listener: std::net::TcpListener,
    shared: Arc<Shared>,
    host_key: PrivateKey,
}

/// What every connection shares.
struct Shared {
    config: ServeConfig,
    keys: Vec<PublicKey>,
    log: Arc<Log>,
    sessions: Mutex<HashMap<u64, (IpAddr, std::sync::mpsc::Sender<ToSession>)>>,
    next_connection: AtomicU64,
    /// Sessions whose goodbye is still on its way to the client.
    writers: AtomicUsize,
    /// Connections open now, by address (logged in or not).
    connections: Mutex<HashMap<IpAddr, usize>>,
    stopping: std::sync::atomic::AtomicBool,
}

/// Reads the host key (making it the first time), the authorized keys and the log, and
/// binds the address.
pub fn bind(config: ServeConfig) -> Result<Bound, ServeError> {
    let keys = match (&config.authorized_keys, config.open) {
        (Some(path), _) => config::authorized_keys(path)?,
        (None, true) => Vec::new(),
        (None, false) => return Err(ServeError::NoAccess),
    };
    let host_key = config::host_key(&config.host_key)?;
    let log_path = config.log_path();
    let log = Log::open(&log_path).map_err(|error| ServeError::Log {
        path: log_path,
        error,
    })?;
    let listener =
        std::net::TcpListener::bind(config.listen).map_err(|error| ServeError::Listen {
            addr: config.listen,
            error,
        })?;
    listener
        .set_nonblocking(true)
        .map_err(ServeError::Runtime)?;
    let shared = Arc::new(Shared {
        config,
        keys,
        log: Arc::new(log),
        sessions: Mutex::new(HashMap::new()),
        next_connection: AtomicU64::new(1),
        writers: AtomicUsize::new(0),
        connections: Mutex::new(HashMap::new()),
        stopping: Default::default(),
    });
    Ok(Bound {
        listener,
        shared,
        host_key,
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

    /// Serves until SIGTERM or SIGINT, then ends every session (each says goodbye and
    /// autosaves) and returns.
    pub fn run(self) -> Result<(), ServeError> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .map_err(ServeError::Runtime)?;
        let result = runtime.block_on(self.serve());
        runtime.shutdown_timeout(Duration::from_secs(1));
        result
    }

    async fn serve(self) -> Result<(), ServeError> {
        use tokio::signal::unix::{SignalKind, signal};
        let Bound {
            listener,
            shared,
            host_key,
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
        let mut server = ServerState {
            shared: shared.clone(),
        };
        let running = server.run_on_socket(russh_config, &listener);
        let handle = running.handle();
        let signal = tokio::select! {
            result = running => {
                result.map_err(ServeError::Runtime)?;
                "stopped"
            }
            _ = terminate.recv() => "SIGTERM",
            _ = interrupt.recv() => "SIGINT",
        };
        shared.log.line(&format!("{signal}: ending every session"));
        stop(&shared).await;
        handle.shutdown("the server is stopping".into());
        tokio::time::sleep(Duration::from_millis(100)).await;
        shared.log.line("stopped");
        Ok(())
    }
}

/// Tells every session to end and waits (a while at most) until each has said goodbye.
async fn stop(shared: &Shared) {
    shared.stopping.store(true, Ordering::SeqCst);
    {
        let sessions = shared.sessions.lock().unwrap_or_else(|p| p.into_inner());
        for (_, tx) in sessions.values() {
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

/// A session's place under the caps, given back on drop.
struct Slot {
    shared: Arc<Shared>,
    id: u64,
}

impl Drop for Slot {
    fn drop(&mut self) {
        self.shared
            .sessions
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
        })
    }

    fn allowed(&self, key: &PublicKey) -> bool {
        self.config.open || self.keys.iter().any(|k| k.key_data() == key.key_data())
    }

    /// Counts a new connection from `ip`, or says why it is one too many (a refused one
    /// is not counted, so that a flood of refused connections holds no place).
    fn connect(&self, ip: IpAddr) -> Option<String> {
        let mut open = self.connections.lock().unwrap_or_else(|p| p.into_inner());
        let total: usize = open.values().sum();
        let here = open.get(&ip).copied().unwrap_or(0) + 1;
        let c = &self.config;
        if total + 1 > c.max_sessions + SPARE_CONNECTIONS {
            return Some(format!("{} connections open", total + 1));
        }
        if here > c.max_per_address + SPARE_PER_ADDRESS {
            return Some(format!("{here} connections open from this address"));
        }
        open.insert(ip, here);
        None
    }

    fn disconnect(&self, ip: IpAddr) {
        let mut open = self.connections.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(n) = open.get_mut(&ip) {
            *n -= 1;
            if *n == 0 {
                open.remove(&ip);
            }
        }
    }
}

struct ServerState {
    shared: Arc<Shared>,
}

impl russh::server::Server for ServerState {
    type Handler = Connection;

    fn new_client(&mut self, peer: Option<SocketAddr>) -> Connection {
        let id = self.shared.next_connection.fetch_add(1, Ordering::SeqCst);
        let peer = peer.unwrap_or_else(|| SocketAddr::from(([0, 0, 0, 0], 0)));
        let over = self.shared.connect(peer.ip());
        self.shared.log.line(&match &over {
            None => format!("connection {id} from {peer}"),
            Some(why) => format!("connection {id} from {peer}: refused: {why}"),
        });
        Connection {
            over,
            shared: self.shared.clone(),
            id,
            peer,
            began: Instant::now(),
            user: String::new(),
            key: None,
            authenticated: false,
            channel: None,
            write: None,
            pty: None,
            env: Vec::new(),
            to_session: None,
            typed: Arc::new(AtomicUsize::new(0)),
        }
    }
}

/// One connection: its login, its one session channel, and the way to its app.
struct Connection {
    /// Why this connection is refused before it logs in (too many connections).
    over: Option<String>,
    shared: Arc<Shared>,
    id: u64,
    peer: SocketAddr,
    began: Instant,
    user: String,
    key: Option<PublicKey>,
    authenticated: bool,
    channel: Option<ChannelId>,
    write: Option<ChannelWriteHalf<Msg>>,
    pty: Option<(String, u16, u16)>,
    env: Vec<(String, String)>,
    to_session: Option<std::sync::mpsc::Sender<ToSession>>,
    /// Bytes typed that the session has not read yet.
    typed: Arc<AtomicUsize>,
}

impl Drop for Connection {
    fn drop(&mut self) {
        if self.over.is_none() {
            self.shared.disconnect(self.peer.ip());
        }
        match &self.to_session {
            Some(tx) => {
                let _ = tx.send(ToSession::Hangup(EndReason::Disconnected));
            }
            None => self.shared.log.line(&format!(
                "connection {} from {} closed after {:.1} s without a session{}",
                self.id,
                self.peer,
                self.began.elapsed().as_secs_f64(),
                if self.authenticated {
                    ""
                } else {
                    " (not logged in)"
                }
            )),
        }
    }
}

impl Connection {
    /// The answer to a key offered or proved: a refusal when the connection is over or
    /// the key is not allowed (logged), none when it may go on.
    fn key_refused(&self, user: &str, key: &PublicKey) -> Option<Auth> {
        (!self.shared.allowed(key)).then(|| self.refuse_key(user, key))
    }

    /// A connection refused at its start goes at its first word, holding nothing.
    fn hang_up_if_over(&self) -> Result<(), russh::Error> {
        match self.over {
            Some(_) => Err(russh::Error::Disconnect),
            None => Ok(()),
        }
    }

    fn refuse_key(&self, user: &str, key: &PublicKey) -> Auth {
        self.shared.log.line(&format!(
            "connection {} from {}: refused key {} for user {user}",
            self.id,
            self.peer,
            config::fingerprint(key)
        ));
        Auth::reject()
    }

    /// Ends the channel with one line to the client.
    fn refuse_channel(&self, channel: ChannelId, line: &str, session: &mut Session) {
        let _ = session.data(channel, format!("{line}\r\n").into_bytes());
        let _ = session.exit_status_request(channel, 1);
        let _ = session.eof(channel);
        let _ = session.close(channel);
    }

    /// Who logged in on this connection, and the folder of their saves (a new one for a
    /// visitor without a key: the time tells it apart).
    fn visitor(&self) -> Visitor {
        let stamp = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default()
            .as_micros() as u64;
        Visitor {
            user: self.user.clone(),
            key: self.key.as_ref().map(config::fingerprint),
            addr: self.peer,
            folder: config::folder_name(&self.user, self.key.as_ref(), stamp),
        }
    }

    /// Starts the app for this connection, or refuses it with one line.
    fn start(&mut self, channel: ChannelId, session: &mut Session) {
        let Some((term, columns, rows)) = self.pty.clone() else {
            self.shared.log.line(&format!(
                "connection {} from {}: refused, no terminal asked for",
                self.id, self.peer
            ));
            let line = "sorter serve shows the app on a terminal: connect with ssh -t";
            self.refuse_channel(channel, line, session);
            return;
        };
        let Some(write) = self.write.take() else {
            return;
        };
        let (tx, input) = std::sync::mpsc::channel();
        let slot = match self.shared.admit(self.id, self.peer.ip(), tx.clone()) {
            Ok(slot) => slot,
            Err(line) => {
                self.shared.log.line(&format!(
                    "connection {} {} from {}: refused: {line}",
                    self.id, self.user, self.peer
                ));
                self.refuse_channel(channel, &line, session);
                return;
            }
        };
        let visitor = self.visitor();
        let (frames_tx, frames) = tokio::sync::mpsc::channel(session::FRAME_QUEUE);
        let (end_tx, end) = tokio::sync::oneshot::channel();
        let c = &self.shared.config;
        let start = session::Start {
            visitor,
            pty: Pty {
                term,
                columns,
                rows,
                env: std::mem::take(&mut self.env),
            },
            options: c.app.clone(),
            saves: c.saves.clone(),
            idle: c.idle_timeout,
            input,
            frames: frames_tx,
            end: end_tx,
            log: self.shared.log.clone(),
            typed: self.typed.clone(),
        };
        self.shared.writers.fetch_add(1, Ordering::SeqCst);
        let shared = self.shared.clone();
        tokio::spawn(async move {
            write_frames(write, frames, end).await;
            shared.writers.fetch_sub(1, Ordering::SeqCst);
        });
        let spawned = std::thread::Builder::new()
            .name(format!("sorter-session-{}", self.id))
            .spawn(move || {
                let _slot = slot;
                session::run(start);
            });
        if let Err(e) = spawned {
            self.shared.log.line(&format!(
                "connection {} from {}: cannot start a session: {e}",
                self.id, self.peer
            ));
            self.refuse_channel(channel, "sorter serve: cannot start a session now", session);
            return;
        }
        self.to_session = Some(tx);
    }

    fn tell(&self, msg: ToSession) {
        if let Some(tx) = &self.to_session {
            let _ = tx.send(msg);
        }
    }
}

/// Sends a session's frames to the channel as they come (waiting for the client's window,
/// so that nothing piles up inside the SSH layer), then its goodbye, and closes it.
async fn write_frames(
    write: ChannelWriteHalf<Msg>,
    mut frames: tokio::sync::mpsc::Receiver<Vec<u8>>,
    mut end: tokio::sync::oneshot::Receiver<Vec<u8>>,
) {
    let mut goodbye = None;
    let mut ended = false;
    loop {
        let frame = tokio::select! {
            biased;
            bye = &mut end => {
                goodbye = bye.ok();
                ended = true;
                break;
            }
            frame = frames.recv() => frame,
        };
        let Some(frame) = frame else { break };
        tokio::select! {
            biased;
            bye = &mut end => {
                goodbye = bye.ok();
                ended = true;
                break;
            }
            sent = write.data_bytes(frame) => if sent.is_err() { return },
        }
    }
    if !ended {
        goodbye = tokio::time::timeout(Duration::from_secs(2), end)
            .await
            .ok()
            .and_then(Result::ok);
    }
    let brief = Duration::from_secs(2);
    if let Some(bytes) = goodbye {
        let _ = tokio::time::timeout(brief, write.data_bytes(bytes)).await;
    }
    let _ = tokio::time::timeout(brief, write.exit_status(0)).await;
    let _ = tokio::time::timeout(brief, write.eof()).await;
    let _ = tokio::time::timeout(brief, write.close()).await;
}

/// The largest side of a terminal a session draws: a PTY request of 65535 x 65535 would
/// ask for billions of cells (and abort the whole server), a real terminal is far smaller.
const MAX_SIDE: u32 = 500;

fn small(n: u32) -> u16 {
    n.clamp(1, MAX_SIDE) as u16
}

impl russh::server::Handler for Connection {
    type Error = russh::Error;

    async fn auth_none(&mut self, _user: &str) -> Result<Auth, Self::Error> {
        self.hang_up_if_over()?;
        Ok(Auth::reject())
    }

    async fn auth_publickey_offered(
        &mut self,
        user: &str,
        offer: russh::server::PublicKeyOffer<'_>,
    ) -> Result<Auth, Self::Error> {
        self.hang_up_if_over()?;
        Ok(self
            .key_refused(user, offer.public_key)
            .unwrap_or(Auth::Accept))
    }

    /// The same signature as `auth_publickey_offered` (russh's trait): the key offered
    /// is checked before the client signs with it, and again once it has.
    async fn auth_publickey(
        &mut self,
        user: &str,
        key: russh::server::VerifiedPublicKey<'_>,
    ) -> Result<Auth, Self::Error> {
        self.hang_up_if_over()?;
        if let Some(refused) = self.key_refused(user, key.public_key) {
            return Ok(refused);
        }
        self.user = user.to_string();
        self.key = Some(key.public_key.clone());
        self.authenticated = true;
        self.shared.log.line(&format!(
            "connection {} from {}: {user} logged in with key {}",
            self.id,
            self.peer,
            config::fingerprint(key.public_key)
        ));
        Ok(Auth::Accept)
    }

    async fn auth_keyboard_interactive<'a>(
        &'a mut self,
        user: &str,
        _submethods: &str,
        _response: Option<russh::server::Response<'a>>,
    ) -> Result<Auth, Self::Error> {
        self.hang_up_if_over()?;
        if !self.shared.config.open {
            return Ok(Auth::reject());
        }
        self.user = user.to_string();
        self.authenticated = true;
        self.shared.log.line(&format!(
            "connection {} from {}: {user} logged in without a key (--open)",
            self.id, self.peer
        ));
        Ok(Auth::Accept)
    }

    async fn channel_open_session(
        &mut self,
        channel: Channel<Msg>,
        reply: ChannelOpenHandle,
        _session: &mut Session,
    ) -> Result<(), Self::Error> {
        if self.channel.is_some() {
            // one app per connection
            reply
                .reject(russh::ChannelOpenFailure::AdministrativelyProhibited)
                .await;
            return Ok(());
        }
        self.channel = Some(channel.id());
        let (mut read, write) = channel.split();
        // the handler's callbacks carry what the client sends; the channel's own copy of
        // it is read and let go, so that it never fills up
        tokio::spawn(async move { while read.wait().await.is_some() {} });
        self.write = Some(write);
        reply.accept().await;
        Ok(())
    }

    async fn pty_request(
        &mut self,
        channel: ChannelId,
        term: &str,
        col_width: u32,
        row_height: u32,
        _pix_width: u32,
        _pix_height: u32,
        _modes: &[(russh::Pty, u32)],
        session: &mut Session,
    ) -> Result<(), Self::Error> {
        if Some(channel) != self.channel || self.to_session.is_some() {
            return session.channel_failure(channel);
        }
        let term: String = term.chars().take(64).collect();
        self.pty = Some((term, small(col_width), small(row_height)));
        session.channel_success(channel)
    }

    async fn env_request(
        &mut self,
        channel: ChannelId,
        variable_name: &str,
        variable_value: &str,
        session: &mut Session,
    ) -> Result<(), Self::Error> {
        if ENV_KEPT.contains(&variable_name) && self.env.len() < ENV_KEPT.len() {
            let value: String = variable_value.chars().take(64).collect();
            self.env.push((variable_name.to_string(), value));
            session.channel_success(channel)
        } else {
            session.channel_failure(channel)
        }
    }

    async fn shell_request(
        &mut self,
        channel: ChannelId,
        session: &mut Session,
    ) -> Result<(), Self::Error> {
        // no shell: the app
        if Some(channel) != self.channel || self.to_session.is_some() || self.write.is_none() {
            return session.channel_failure(channel);
        }
        session.channel_success(channel)?;
        self.start(channel, session);
        Ok(())
    }

    async fn exec_request(
        &mut self,
        channel: ChannelId,
        data: &[u8],
        session: &mut Session,
    ) -> Result<(), Self::Error> {
        self.shared.log.line(&format!(
            "connection {} {} from {}: refused a command ({})",
            self.id,
            self.user,
            self.peer,
            String::from_utf8_lossy(&data[..data.len().min(80)])
        ));
        session.channel_failure(channel)
    }

    async fn subsystem_request(
        &mut self,
        channel: ChannelId,
        name: &str,
        session: &mut Session,
    ) -> Result<(), Self::Error> {
        self.shared.log.line(&format!(
            "connection {} {} from {}: refused the subsystem {name}",
            self.id, self.user, self.peer
        ));
        session.channel_failure(channel)
    }

    async fn x11_request(
        &mut self,
        channel: ChannelId,
        _single_connection: bool,
        _x11_auth_protocol: &str,
        _x11_auth_cookie: &str,
        _x11_screen_number: u32,
        session: &mut Session,
    ) -> Result<(), Self::Error> {
        session.channel_failure(channel)
    }

    async fn data(
        &mut self,
        _channel: ChannelId,
        data: &[u8],
        _session: &mut Session,
    ) -> Result<(), Self::Error> {
        // typing before the app runs goes nowhere; faster than the app reads, it is
        // dropped, never piled up
        if self.to_session.is_some()
            && self.typed.load(Ordering::SeqCst) + data.len() <= session::MAX_TYPED
        {
            self.typed.fetch_add(data.len(), Ordering::SeqCst);
            self.tell(ToSession::Bytes(data.to_vec()));
        }
        Ok(())
    }

    async fn window_change_request(
        &mut self,
        _channel: ChannelId,
        col_width: u32,
        row_height: u32,
        _pix_width: u32,
        _pix_height: u32,
        _session: &mut Session,
    ) -> Result<(), Self::Error> {
        self.tell(ToSession::Resize(small(col_width), small(row_height)));
        Ok(())
    }

    async fn channel_eof(
        &mut self,
        _channel: ChannelId,
        _session: &mut Session,
    ) -> Result<(), Self::Error> {
        self.tell(ToSession::Hangup(EndReason::Disconnected));
        Ok(())
    }

    /// The same as `channel_eof`: a client may send either or both as it goes, and each
    /// ends the session (russh's trait has the two callbacks).
    async fn channel_close(
        &mut self,
        _channel: ChannelId,
        _session: &mut Session,
    ) -> Result<(), Self::Error> {
        self.tell(ToSession::Hangup(EndReason::Disconnected));
        Ok(())
    }
}

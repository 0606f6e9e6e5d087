//! One connection as russh's handler: its login (keys checked, refusals logged and
//! delayed), its one session channel, and the way to its app. Everything the client chose
//! (a user name, a command) goes into the log cut and escaped, and the lines of a
//! connection that is not in a session collapse per address ([`Log::collapsed`]).

use super::listen::ConnState;
use super::log::client_text;
use super::session::{self, EndReason, Pty, ToSession, Visitor};
use super::{Shared, config, watcher};
use russh::keys::PublicKey;
use russh::server::{Auth, ChannelOpenHandle, Msg, Session};
use russh::{Channel, ChannelId, ChannelWriteHalf};
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// Environment variables a client may send (the rest are ignored).
const ENV_KEPT: [&str; 4] = ["COLORTERM", "LANG", "LC_ALL", "LC_CTYPE"];

/// One connection: its login, its one session channel, and the way to its app.
pub(super) struct Connection {
    shared: Arc<Shared>,
    id: u64,
    peer: SocketAddr,
    began: Instant,
    user: String,
    key: Option<PublicKey>,
    authenticated: bool,
    /// A key was offered (a connection that offered none is logged as refused without one).
    offered_key: bool,
    channel: Option<ChannelId>,
    write: Option<ChannelWriteHalf<Msg>>,
    pty: Option<(String, u16, u16)>,
    env: Vec<(String, String)>,
    to_session: Option<std::sync::mpsc::Sender<ToSession>>,
    /// Bytes typed that the session has not read yet.
    typed: Arc<AtomicUsize>,
    /// What the connection's task learns from it: in a session, the session over.
    state: Arc<ConnState>,
}

impl Drop for Connection {
    fn drop(&mut self) {
        match &self.to_session {
            Some(tx) => {
                let _ = tx.send(ToSession::Hangup(EndReason::Disconnected));
            }
            None => self.closed_without_session(),
        }
    }
}

impl Connection {
    pub(super) fn new(
        shared: Arc<Shared>,
        id: u64,
        peer: SocketAddr,
        state: Arc<ConnState>,
    ) -> Self {
        Connection {
            shared,
            id,
            peer,
            began: Instant::now(),
            user: String::new(),
            key: None,
            authenticated: false,
            offered_key: false,
            channel: None,
            write: None,
            pty: None,
            env: Vec::new(),
            to_session: None,
            typed: Arc::new(AtomicUsize::new(0)),
            state,
        }
    }

    /// The lines of a connection that ends before a session: a login tried without a key
    /// (as a refused key is), and how it ended.
    fn closed_without_session(&self) {
        let log = &self.shared.log;
        let ip = self.peer.ip();
        if !self.authenticated && !self.offered_key && !self.user.is_empty() {
            log.collapsed(
                ip,
                "refused logins",
                &format!(
                    "connection {} from {}: refused user {} without a key",
                    self.id, self.peer, self.user
                ),
            );
        }
        let took = self.began.elapsed();
        let how = if took >= self.shared.config.limits.login_grace() {
            "dropped at the login grace time"
        } else {
            "closed"
        };
        log.collapsed(
            ip,
            "connections closed without a session",
            &format!(
                "connection {} from {}: {how} after {:.1} s without a session{}",
                self.id,
                self.peer,
                took.as_secs_f64(),
                if self.authenticated {
                    ""
                } else {
                    " (not logged in)"
                }
            ),
        );
    }

    /// The answer to a key offered or proved: a refusal when the key is not allowed
    /// (logged), none when it may go on.
    fn key_refused(&mut self, user: &str, key: &PublicKey) -> Option<Auth> {
        self.offered_key = true;
        (!self.shared.allowed(user, key)).then(|| self.refuse_key(user, key))
    }

    fn refuse_key(&self, user: &str, key: &PublicKey) -> Auth {
        self.shared.log.collapsed(
            self.peer.ip(),
            "refused logins",
            &format!(
                "connection {} from {}: refused key {} for user {}",
                self.id,
                self.peer,
                config::fingerprint(key),
                client_text(user)
            ),
        );
        Auth::reject()
    }

    /// A line about a request refused on a logged-in connection, collapsed per address.
    fn refused(&self, what: &str) {
        self.shared.log.collapsed(
            self.peer.ip(),
            "refused requests",
            &format!(
                "connection {} {} from {}: {what}",
                self.id, self.user, self.peer
            ),
        );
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
            self.refused("refused, no terminal asked for");
            let line = "sorter serve shows the app on a terminal: connect with ssh -t";
            self.refuse_channel(channel, line, session);
            return;
        };
        let Some(write) = self.write.take() else {
            return;
        };
        let (tx, input) = std::sync::mpsc::channel();
        if self.shared.watching(&self.user) {
            return self.start_watcher(channel, session, (write, tx, input), (columns, rows), term);
        }
        if self.shared.config.screen_only {
            let line = format!(
                "sorter tui --share shows one screen, read-only: log in as {}",
                config::WATCHER
            );
            self.refused(&format!("refused: {line}"));
            self.refuse_channel(channel, &line, session);
            return;
        }
        let slot = match self.shared.admit(self.id, self.peer.ip(), tx.clone()) {
            Ok(slot) => slot,
            Err(line) => {
                self.refused(&format!("refused: {line}"));
                self.refuse_channel(channel, &line, session);
                return;
            }
        };
        let visitor = self.visitor();
        let (frames_tx, frames) = tokio::sync::mpsc::channel(session::FRAME_QUEUE);
        let (end_tx, end) = tokio::sync::oneshot::channel();
        let c = &self.shared.config;
        let present = c.audience.present.then(|| session::Presenting {
            stage: self.shared.stage.clone(),
            id: self.id,
            wake: tx.clone(),
        });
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
            unattended: c.limits.unattended(),
            max_memory: c.limits.max_session_memory,
            input,
            frames: frames_tx,
            end: end_tx,
            log: self.shared.log.clone(),
            typed: self.typed.clone(),
            share: self.shared.shares.join(self.peer.ip(), Instant::now()),
            present,
        };
        let stack = Some(super::memory::SESSION_STACK);
        self.launch(
            channel,
            session,
            (write, frames, end),
            tx,
            stack,
            move || {
                let _slot = slot;
                session::run(start);
            },
        );
    }

    /// A watcher of the presenter's robot, or the one line that refuses them.
    fn start_watcher(
        &mut self,
        channel: ChannelId,
        session: &mut Session,
        (write, tx, input): (
            ChannelWriteHalf<Msg>,
            std::sync::mpsc::Sender<ToSession>,
            std::sync::mpsc::Receiver<ToSession>,
        ),
        (columns, rows): (u16, u16),
        term: String,
    ) {
        let most = self.shared.config.audience.max_watchers as usize;
        let Some(seat) = self.shared.stage.watch((columns, rows), most) else {
            let line =
                format!("sorter serve: all {most} places to watch are taken; try again later");
            self.refused(&format!("refused: {line}"));
            self.refuse_channel(channel, &line, session);
            return;
        };
        let (frames_tx, frames) = tokio::sync::mpsc::channel(session::FRAME_QUEUE);
        let (end_tx, end) = tokio::sync::oneshot::channel();
        let start = watcher::Start {
            visitor: self.visitor(),
            pty: Pty {
                term,
                columns,
                rows,
                env: std::mem::take(&mut self.env),
            },
            input,
            frames: frames_tx,
            end: end_tx,
            log: self.shared.log.clone(),
            typed: self.typed.clone(),
            seat,
        };
        let Some(slot) = self
            .shared
            .seat_watcher(self.id, self.peer.ip(), tx.clone())
        else {
            let line = "sorter serve: the server is stopping; try again later";
            self.refused(&format!("refused: {line}"));
            self.refuse_channel(channel, line, session);
            return;
        };
        self.launch(
            channel,
            session,
            (write, frames, end),
            tx,
            None,
            move || {
                let _slot = slot;
                watcher::run(start)
            },
        );
    }

    /// Sends the frames of `body` (a session's or a watcher's thread) to the channel, and
    /// runs it on a thread of its own, with a stack of `stack` bytes (std's default when
    /// none is given).
    fn launch(
        &mut self,
        channel: ChannelId,
        session: &mut Session,
        (write, frames, end): (
            ChannelWriteHalf<Msg>,
            tokio::sync::mpsc::Receiver<Vec<u8>>,
            tokio::sync::oneshot::Receiver<Vec<u8>>,
        ),
        tx: std::sync::mpsc::Sender<ToSession>,
        stack: Option<usize>,
        body: impl FnOnce() + Send + 'static,
    ) {
        self.shared.writers.fetch_add(1, Ordering::SeqCst);
        let shared = self.shared.clone();
        let state = self.state.clone();
        tokio::spawn(async move {
            write_frames(write, frames, end).await;
            shared.writers.fetch_sub(1, Ordering::SeqCst);
            state.ended.notify_one();
        });
        let mut thread = std::thread::Builder::new().name(format!("sorter-session-{}", self.id));
        if let Some(bytes) = stack {
            thread = thread.stack_size(bytes);
        }
        let spawned = thread.spawn(body);
        if let Err(e) = spawned {
            self.shared.log.line(&format!(
                "connection {} from {}: cannot start a session: {e}",
                self.id, self.peer
            ));
            self.refuse_channel(channel, "sorter serve: cannot start a session now", session);
            return;
        }
        self.to_session = Some(tx);
        self.state.started.store(true, Ordering::SeqCst);
        self.shared.admission.started(self.peer.ip());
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

    async fn auth_none(&mut self, user: &str) -> Result<Auth, Self::Error> {
        self.user = client_text(user);
        Ok(Auth::reject())
    }

    async fn auth_publickey_offered(
        &mut self,
        user: &str,
        offer: russh::server::PublicKeyOffer<'_>,
    ) -> Result<Auth, Self::Error> {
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
        if let Some(refused) = self.key_refused(user, key.public_key) {
            return Ok(refused);
        }
        self.user = client_text(user);
        self.key = Some(key.public_key.clone());
        self.authenticated = true;
        self.shared.log.line(&format!(
            "connection {} from {}: {} logged in with key {}",
            self.id,
            self.peer,
            self.user,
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
        if !self.shared.config.open {
            return Ok(Auth::reject());
        }
        self.user = client_text(user);
        self.authenticated = true;
        self.shared.log.line(&format!(
            "connection {} from {}: {} logged in without a key (--open)",
            self.id, self.peer, self.user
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
        let command = String::from_utf8_lossy(&data[..data.len().min(1024)]);
        self.refused(&format!("refused a command ({})", client_text(&command)));
        session.channel_failure(channel)
    }

    async fn subsystem_request(
        &mut self,
        channel: ChannelId,
        name: &str,
        session: &mut Session,
    ) -> Result<(), Self::Error> {
        self.refused(&format!("refused the subsystem {}", client_text(name)));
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
        channel: ChannelId,
        session: &mut Session,
    ) -> Result<(), Self::Error> {
        self.channel_eof(channel, session).await
    }
}

//! The listener, which never stops: an accept that fails (out of descriptors, say) is
//! retried after a back-off of 5 ms doubling to 1 s, with one log line per burst; a new
//! connection is admitted or closed at once, holding nothing ([`Admission`]); an admitted
//! one runs with its login grace: not in a session by then, it is dropped whatever it
//! sent, keepalives and IGNORE packets included.

use super::Shared;
use super::connection::Connection;
use crate::serve::limits::MaxStartups;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;
use std::net::{IpAddr, SocketAddr};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::sync::watch;

/// The first wait after a failed accept, and the longest.
pub const BACKOFF_FIRST: Duration = Duration::from_millis(5);
pub const BACKOFF_LAST: Duration = Duration::from_secs(1);
/// A failed accept this long after the last one starts a new burst (and a new log line).
const BURST_GAP: Duration = Duration::from_secs(10);

/// How long a connection stays once its session said goodbye (for the goodbye to arrive).
const AFTER_SESSION: Duration = Duration::from_secs(2);
/// How long a connection has, once the server stops, to take its disconnect message.
const AT_STOP: Duration = Duration::from_secs(1);

/// Accepts connections until `stop` turns true: each admitted runs on a task of its own
/// ([`connection`]), each refused is closed at once, and a failed accept is retried after
/// a back-off.
pub(super) async fn accept(
    listener: tokio::net::TcpListener,
    shared: Arc<Shared>,
    config: Arc<russh::server::Config>,
    mut stop: watch::Receiver<bool>,
) {
    let mut backoff = Backoff::default();
    loop {
        let accepted = tokio::select! {
            accepted = listener.accept() => accepted,
            _ = stop.changed() => return,
        };
        match accepted {
            Ok((stream, peer)) => {
                backoff.succeeded();
                let admitted = match shared.stopping.load(Ordering::SeqCst) {
                    true => Err("the server is stopping".to_string()),
                    false => shared.admission.admit(peer.ip()),
                };
                if let Err(why) = admitted {
                    drop(stream);
                    shared.log.collapsed(
                        peer.ip(),
                        "connections refused",
                        &format!("connection from {peer} refused at once: {why}"),
                    );
                    continue;
                }
                let id = shared.next_connection.fetch_add(1, Ordering::SeqCst);
                tokio::spawn(connection(
                    shared.clone(),
                    config.clone(),
                    stream,
                    peer,
                    id,
                    stop.clone(),
                ));
            }
            Err(e) => {
                let (wait, burst) = backoff.failed(Instant::now());
                if burst {
                    shared.log.line(&format!(
                        "cannot accept a connection: {e}; retrying after {} ms, up to {} ms",
                        wait.as_millis(),
                        BACKOFF_LAST.as_millis()
                    ));
                }
                tokio::select! {
                    _ = tokio::time::sleep(wait) => {}
                    _ = stop.changed() => return,
                }
            }
        }
    }
}

/// What a connection's task and its handler share.
#[derive(Default)]
pub(super) struct ConnState {
    /// A session runs (or ran) on this connection: the login grace no longer applies.
    pub started: AtomicBool,
    /// The session said its goodbye.
    pub ended: tokio::sync::Notify,
}

/// Gives a connection's place back however its task ends.
struct Counted {
    shared: Arc<Shared>,
    ip: IpAddr,
    state: Arc<ConnState>,
}

impl Drop for Counted {
    fn drop(&mut self) {
        let pending = !self.state.started.load(Ordering::SeqCst);
        self.shared.admission.closed(self.ip, pending);
        if !pending {
            // the session's connection let its buffers go: the workers give them back
            super::memory::ended();
        }
    }
}

/// One admitted connection: the SSH session until it ends, until the login grace is over
/// without a session, until its session said goodbye, or until the server stops.
async fn connection(
    shared: Arc<Shared>,
    config: Arc<russh::server::Config>,
    stream: tokio::net::TcpStream,
    peer: SocketAddr,
    id: u64,
    mut stop: watch::Receiver<bool>,
) {
    let state = Arc::new(ConnState::default());
    let _counted = Counted {
        shared: shared.clone(),
        ip: peer.ip(),
        state: state.clone(),
    };
    // keys and frames go at once, not held back to fill a packet (Nagle's algorithm
    // with delayed acknowledgements would add some 40 ms to each)
    let _ = stream.set_nodelay(config.nodelay);
    let deadline = tokio::time::Instant::now() + shared.config.limits.login_grace();
    let handler = Connection::new(shared.clone(), id, peer, state.clone());
    // the version exchange is the client's first word: it has the grace time too
    let started = tokio::time::timeout_at(
        deadline,
        russh::server::start_stream(config, stream, handler),
    );
    let Ok(Ok((handle, session))) = started.await else {
        return;
    };
    let grace = async {
        tokio::time::sleep_until(deadline).await;
        if state.started.load(Ordering::SeqCst) {
            std::future::pending::<()>().await;
        }
    };
    let said_goodbye = async {
        state.ended.notified().await;
        tokio::time::sleep(AFTER_SESSION).await;
    };
    let stopped = async move {
        let _ = stop.wait_for(|stopping| *stopping).await;
    };
    tokio::pin!(session);
    tokio::select! {
        _ = &mut session => {}
        _ = grace => {}
        _ = said_goodbye => {}
        _ = stopped => {
            let bye = handle.disconnect(
                russh::Disconnect::ByApplication,
                "the server is stopping".into(),
                String::new(),
            );
            let _ = tokio::time::timeout(AT_STOP, async {
                let _ = bye.await;
                let _ = (&mut session).await;
            })
            .await;
        }
    }
}

/// The waits between failed accepts.
#[derive(Debug, Default)]
pub struct Backoff {
    next: Option<Duration>,
    last_failure: Option<Instant>,
}

impl Backoff {
    /// An accept failed at `now`: how long to wait before the next, and whether this
    /// failure starts a burst (and so is logged).
    pub fn failed(&mut self, now: Instant) -> (Duration, bool) {
        let burst = self
            .last_failure
            .is_none_or(|at| now.duration_since(at) >= BURST_GAP);
        let wait = self.next.unwrap_or(BACKOFF_FIRST);
        self.next = Some((wait * 2).min(BACKOFF_LAST));
        self.last_failure = Some(now);
        (wait, burst)
    }

    /// An accept succeeded: the next failure waits the shortest time again.
    pub fn succeeded(&mut self) {
        self.next = None;
    }
}

/// The caps a new connection is admitted under.
#[derive(Clone, Debug)]
pub struct Caps {
    /// Connections open at once at most (sessions and connections logging in).
    pub connections: usize,
    /// Connections from one address at most.
    pub per_address: usize,
    /// Connections not yet in a session (logging in), in all and from one address.
    pub startups: MaxStartups,
    pub startups_per_address: usize,
}

/// The connections open, by address: those not yet in a session (`pending`) and all.
#[derive(Debug, Default)]
struct Counts {
    open: usize,
    pending: usize,
    by_address: HashMap<IpAddr, (usize, usize)>,
}

/// Which new connections are let in: the caps, and the seeded draw of the random early
/// drop.
pub struct Admission {
    caps: Caps,
    counts: Mutex<Counts>,
    rng: Mutex<ChaCha8Rng>,
}

impl Admission {
    pub fn new(caps: Caps, rng: ChaCha8Rng) -> Admission {
        Admission {
            caps,
            counts: Mutex::new(Counts::default()),
            rng: Mutex::new(rng),
        }
    }

    pub fn caps(&self) -> &Caps {
        &self.caps
    }

    fn counts(&self) -> std::sync::MutexGuard<'_, Counts> {
        self.counts.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Counts a new connection from `ip` as logging in, or says why it is closed at once.
    pub fn admit(&self, ip: IpAddr) -> Result<(), String> {
        let mut counts = self.counts();
        let c = &self.caps;
        let (here, pending_here) = counts.by_address.get(&ip).copied().unwrap_or((0, 0));
        if counts.open >= c.connections {
            return Err(format!(
                "{} connections open, the most allowed",
                counts.open
            ));
        }
        if here >= c.per_address {
            return Err(format!("{here} connections open from this address"));
        }
        if pending_here >= c.startups_per_address {
            return Err(format!(
                "{pending_here} connections logging in from this address"
            ));
        }
        let chance = c.startups.drop_percent(counts.pending);
        if chance > 0.0 {
            let draw: f64 = self
                .rng
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .random_range(0.0..100.0);
            if draw < chance {
                return Err(format!(
                    "{} connections logging in (random early drop at {chance:.0}%)",
                    counts.pending
                ));
            }
        }
        counts.open += 1;
        counts.pending += 1;
        let entry = counts.by_address.entry(ip).or_default();
        *entry = (entry.0 + 1, entry.1 + 1);
        Ok(())
    }

    /// The connection from `ip` is in a session now: it no longer counts as logging in.
    pub fn started(&self, ip: IpAddr) {
        let mut counts = self.counts();
        counts.pending = counts.pending.saturating_sub(1);
        if let Some(entry) = counts.by_address.get_mut(&ip) {
            entry.1 = entry.1.saturating_sub(1);
        }
    }

    /// The connection from `ip` closed (`pending` when it never got to a session).
    pub fn closed(&self, ip: IpAddr, pending: bool) {
        let mut counts = self.counts();
        counts.open = counts.open.saturating_sub(1);
        if pending {
            counts.pending = counts.pending.saturating_sub(1);
        }
        if let Some(entry) = counts.by_address.get_mut(&ip) {
            entry.0 = entry.0.saturating_sub(1);
            if pending {
                entry.1 = entry.1.saturating_sub(1);
            }
            if entry.0 == 0 {
                counts.by_address.remove(&ip);
            }
        }
    }

    /// Connections open now, and those of them logging in.
    pub fn open(&self) -> (usize, usize) {
        let counts = self.counts();
        (counts.open, counts.pending)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn serve_accept_errors_back_off_5_ms_doubling_to_1_s() {
        let mut b = Backoff::default();
        let t0 = Instant::now();
        let waits: Vec<(u128, bool)> = (0..10)
            .map(|i| {
                let (w, burst) = b.failed(t0 + Duration::from_millis(i));
                (w.as_millis(), burst)
            })
            .collect();
        let ms: Vec<u128> = waits.iter().map(|w| w.0).collect();
        assert_eq!(ms, [5, 10, 20, 40, 80, 160, 320, 640, 1000, 1000]);
        // one burst: only its first failure is logged
        assert_eq!(waits.iter().filter(|w| w.1).count(), 1);
        // a success starts the waits afresh, and a failure long after is a new burst
        b.succeeded();
        assert_eq!(
            b.failed(t0 + Duration::from_millis(20)),
            (BACKOFF_FIRST, false)
        );
        b.succeeded();
        assert_eq!(
            b.failed(t0 + Duration::from_secs(30)),
            (BACKOFF_FIRST, true)
        );
    }

    fn caps() -> Caps {
        Caps {
            connections: 40,
            per_address: 6,
            startups: MaxStartups::parse("4:50:8").unwrap(),
            startups_per_address: 2,
        }
    }

    #[test]
    fn serve_admission_caps_connections_logging_in_per_address() {
        let a = Admission::new(caps(), ChaCha8Rng::seed_from_u64(1));
        let ip: IpAddr = "127.0.0.2".parse().unwrap();
        assert!(a.admit(ip).is_ok());
        assert!(a.admit(ip).is_ok());
        let refused = a.admit(ip).unwrap_err();
        assert!(refused.contains("2 connections logging in"), "{refused}");
        // one logs in and starts a session: another may log in
        a.started(ip);
        assert!(a.admit(ip).is_ok());
        // one that never logged in closes: another may come
        a.closed(ip, true);
        assert!(a.admit(ip).is_ok());
        assert_eq!(a.open(), (3, 2));
        // the sessions from one address count towards its connections
        for _ in 0..3 {
            a.started(ip);
            a.admit(ip).unwrap();
        }
        let refused = a.admit(ip).unwrap_err();
        assert!(
            refused.contains("6 connections open from this address"),
            "{refused}"
        );
    }

    #[test]
    fn serve_random_early_drop_between_start_and_full() {
        let a = Admission::new(
            Caps {
                startups_per_address: 1000,
                per_address: 1000,
                ..caps()
            },
            ChaCha8Rng::seed_from_u64(7),
        );
        let ip: IpAddr = "127.0.0.2".parse().unwrap();
        // below start: every one is let in
        for _ in 0..4 {
            a.admit(ip).unwrap();
        }
        // from start to full: some are dropped, some not; at full, every one
        let mut dropped = 0;
        let mut tried = 0;
        while a.open().1 < 8 {
            tried += 1;
            if a.admit(ip).is_err() {
                dropped += 1;
            }
            assert!(tried < 1000);
        }
        assert!(dropped > 0 && dropped < tried, "{dropped} of {tried}");
        for _ in 0..100 {
            assert!(
                a.admit(ip)
                    .unwrap_err()
                    .contains("random early drop at 100%")
            );
        }
        // the draws are the seed's: the same seed drops the same ones
        let again = |seed| {
            let a = Admission::new(
                Caps {
                    startups_per_address: 1000,
                    per_address: 1000,
                    ..caps()
                },
                ChaCha8Rng::seed_from_u64(seed),
            );
            (0..40).map(|_| a.admit(ip).is_ok()).collect::<Vec<_>>()
        };
        assert_eq!(again(3), again(3));
    }
}

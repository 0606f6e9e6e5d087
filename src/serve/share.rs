//! The cores shared fairly between the addresses that have sessions: each address may use
//! at most its share (the cores divided by the addresses with a session), however many
//! sessions it opens. A session measures the CPU time its thread used since it last
//! looked and pays it from its address's account; an account in debt holds its sessions
//! back (they wait, their keys still read) until the account is paid. An address alone
//! may use every core: the rule only bites when another address wants its share.
//!
//! The account is a token bucket in CPU seconds: refilled at the share's rate, holding at
//! most [`BURST`], so that a visitor who was quiet gets a short burst at once (a model
//! learned, a fast-forward started) but nobody saves up for a long one.

use std::collections::HashMap;
use std::net::IpAddr;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The most CPU time an account holds unspent.
pub const BURST: Duration = Duration::from_millis(250);

/// Every address's account.
pub struct CpuShares {
    cores: f64,
    accounts: Mutex<HashMap<IpAddr, Account>>,
}

struct Account {
    sessions: usize,
    /// CPU seconds the address may still use; negative when in debt.
    balance: f64,
    at: Instant,
}

impl CpuShares {
    /// Shares of `cores` cores (a fraction of one is fine).
    pub fn new(cores: f64) -> Arc<CpuShares> {
        Arc::new(CpuShares {
            cores,
            accounts: Mutex::new(HashMap::new()),
        })
    }

    /// Shares of `cores` cores, or of the machine's (as the standard library counts them).
    pub fn of(cores: Option<f64>) -> Arc<CpuShares> {
        CpuShares::new(cores.unwrap_or_else(|| {
            std::thread::available_parallelism().map_or(1.0, |n| n.get() as f64)
        }))
    }

    /// A session from `ip` joins its address's account (opened with a full bucket).
    pub fn join(self: &Arc<Self>, ip: IpAddr, now: Instant) -> Share {
        let mut accounts = self.lock();
        let account = accounts.entry(ip).or_insert(Account {
            sessions: 0,
            balance: BURST.as_secs_f64(),
            at: now,
        });
        account.sessions += 1;
        Share {
            shares: self.clone(),
            ip,
        }
    }

    /// The addresses with a session now.
    pub fn addresses(&self) -> usize {
        self.lock().len()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<IpAddr, Account>> {
        self.accounts.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// One session's part in its address's account; leaving the account on drop.
pub struct Share {
    shares: Arc<CpuShares>,
    ip: IpAddr,
}

impl Share {
    /// Pays the `used` CPU time of the work done since the session last rested, at `now`;
    /// how long the session must hold back before it works again (zero when the account
    /// is not in debt). The work's own time refills the account before it is capped, so
    /// a session working at its share exactly neither gains nor owes.
    pub fn pay(&self, used: Duration, now: Instant) -> Duration {
        self.settle(now, used)
    }

    /// The session waits from `now` on (for a key or its next tick): the quiet time
    /// refills the account up to [`BURST`], and no further.
    pub fn rest(&self, now: Instant) {
        self.settle(now, Duration::ZERO);
    }

    fn settle(&self, now: Instant, used: Duration) -> Duration {
        let mut accounts = self.shares.lock();
        let rate = self.shares.cores / accounts.len().max(1) as f64;
        let Some(account) = accounts.get_mut(&self.ip) else {
            return Duration::ZERO;
        };
        let refill = now.saturating_duration_since(account.at).as_secs_f64() * rate;
        account.balance = (account.balance + refill - used.as_secs_f64()).min(BURST.as_secs_f64());
        account.at = now.max(account.at);
        if account.balance >= 0.0 {
            Duration::ZERO
        } else {
            Duration::from_secs_f64(-account.balance / rate)
        }
    }
}

impl Drop for Share {
    fn drop(&mut self) {
        let mut accounts = self.shares.lock();
        if let Some(account) = accounts.get_mut(&self.ip) {
            account.sessions -= 1;
            if account.sessions == 0 {
                accounts.remove(&self.ip);
            }
        }
    }
}

/// The CPU time the calling thread has used since it started.
pub fn thread_cpu_time() -> Duration {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec through a valid pointer.
    if unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) } != 0 {
        return Duration::ZERO;
    }
    Duration::new(
        t.tv_sec.max(0) as u64,
        t.tv_nsec.clamp(0, 999_999_999) as u32,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ip(last: u8) -> IpAddr {
        IpAddr::from([10, 0, 0, last])
    }

    #[test]
    fn an_address_alone_may_use_every_core() {
        let shares = CpuShares::new(2.0);
        let t0 = Instant::now();
        let a = shares.join(ip(1), t0);
        // one second of wall time refills two CPU seconds (capped at the burst): two
        // threads each using a full second are paid for
        let t1 = t0 + Duration::from_secs(1);
        assert_eq!(a.pay(Duration::from_millis(200), t1), Duration::ZERO);
        assert_eq!(shares.addresses(), 1);
    }

    #[test]
    fn an_address_with_many_sessions_gets_one_share() {
        let shares = CpuShares::new(2.0);
        let t0 = Instant::now();
        let attacker: Vec<Share> = (0..4).map(|_| shares.join(ip(1), t0)).collect();
        let _visitor = shares.join(ip(2), t0);
        assert_eq!(shares.addresses(), 2);
        // each of the attacker's 4 sessions uses a full core for a second: 4 CPU seconds
        // against a share of 1 core, so the account owes 3 s less the burst, paid at 1
        // CPU second per second
        let t1 = t0 + Duration::from_secs(1);
        let holds: Vec<Duration> = attacker
            .iter()
            .map(|s| s.pay(Duration::from_secs(1), t1))
            .collect();
        let last = holds[3].as_secs_f64();
        assert!((last - 2.75).abs() < 1e-9, "held back {last} s");
        assert_eq!(
            holds[0],
            Duration::ZERO,
            "the burst and the refill pay the first"
        );
    }

    #[test]
    fn the_burst_is_not_saved_up() {
        let shares = CpuShares::new(1.0);
        let t0 = Instant::now();
        let a = shares.join(ip(1), t0);
        let _b = shares.join(ip(2), t0);
        // an hour of quiet still leaves only the burst: 1 s of work done at once owes
        // 0.75 s at half a core, so the session waits 1.5 s
        let late = t0 + Duration::from_secs(3600);
        a.rest(late);
        let hold = a.pay(Duration::from_secs(1), late).as_secs_f64();
        assert!((hold - 1.5).abs() < 1e-9, "held back {hold} s");
    }

    #[test]
    fn leaving_closes_the_account() {
        let shares = CpuShares::new(2.0);
        let t0 = Instant::now();
        let a = shares.join(ip(1), t0);
        let b = shares.join(ip(1), t0);
        drop(a);
        assert_eq!(shares.addresses(), 1);
        drop(b);
        assert_eq!(shares.addresses(), 0);
    }

    #[test]
    fn the_threads_cpu_time_grows_with_work() {
        let before = thread_cpu_time();
        let mut x = 0u64;
        for i in 0..5_000_000u64 {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(i);
        }
        std::hint::black_box(x);
        assert!(thread_cpu_time() > before);
    }
}

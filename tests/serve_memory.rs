//! A server's memory after its sessions end (issue 23): the server runs in this process,
//! which allocates with mimalloc as the `sorter` binary does and counts the bytes held, so
//! that what the sessions leave behind is seen both as bytes still held (a leak) and as
//! resident memory the allocator keeps. A test binary of its own: no other test's
//! allocations are counted.
// Test code: an unwrap that fails is a failed test, with its message.
#![allow(clippy::unwrap_used)]

#[path = "common/bin.rs"]
mod common;
#[path = "common/ssh.rs"]
mod ssh;

use sorter::out_of_memory::{Counting, Exiting};
use std::time::{Duration, Instant};

#[global_allocator]
static ALLOCATOR: Exiting<Counting<mimalloc::MiMalloc>> =
    Exiting(Counting::new(mimalloc::MiMalloc));

/// A hang guard, not a speed test.
const LIMIT: Duration = Duration::from_secs(90);

const MIB: usize = 1 << 20;

/// The visitors at once: each session has a thread of its own, and its first learning
/// another, whose stacks and heaps are what an ended session may leave behind.
const VISITORS: usize = 8;

/// The bytes held, by the allocator's count.
fn held() -> usize {
    ALLOCATOR.0.live()
}

/// This process's anonymous resident memory (its heap, not its code) in bytes.
fn resident() -> usize {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let kb: usize = status
        .lines()
        .find_map(|l| l.strip_prefix("RssAnon:"))
        .and_then(|v| v.split_whitespace().next()?.parse().ok())
        .unwrap();
    kb << 10
}

/// Waits until `ok` holds, failing with `what` and the numbers after the hang guard.
fn eventually(what: &str, ok: impl Fn() -> bool) {
    let began = Instant::now();
    while !ok() {
        assert!(
            began.elapsed() < LIMIT,
            "{what}: held {:.1} MiB, resident {:.1} MiB",
            held() as f64 / MIB as f64,
            resident() as f64 / MIB as f64
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn serve_gives_back_the_memory_of_ended_sessions() {
    let dir = common::dir("serve-memory");
    let key = ssh::key(1);
    std::fs::write(
        dir.join("authorized_keys"),
        key.public_key().to_openssh().unwrap() + "\n",
    )
    .unwrap();
    let mut config = sorter::serve::ServeConfig::defaults();
    config.listen = "127.0.0.1:0".parse().unwrap();
    config.authorized_keys = Some(dir.join("authorized_keys"));
    config.host_key = dir.join("host_key");
    config.saves = dir.join("saves");
    let bound = sorter::serve::bind(config).unwrap();
    let addr = bound.local_addr();
    std::thread::spawn(move || bound.run().unwrap());
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .unwrap();
    // the server's runtime started, and the first visitor's code paths run once
    runtime.block_on(async {
        let handle = ssh::login(addr, None, "demo", &key, Default::default())
            .await
            .unwrap();
        let channel = ssh::app(&handle).await.unwrap();
        channel.eof().await.unwrap();
        handle
            .disconnect(russh::Disconnect::ByApplication, "", "en")
            .await
            .unwrap();
    });
    std::thread::sleep(Duration::from_secs(1));
    let (held_before, resident_before) = (held(), resident());

    // eight visitors (from addresses of their own) hand the teaching to the oracle at the
    // top speed and fast-forward every second until their sessions hold 96 MiB between them
    let peak = runtime.block_on(async {
        let mut visitors = Vec::new();
        for n in 1..=VISITORS {
            let from = format!("127.0.7.{n}");
            let handle = ssh::login(addr, Some(&from), "demo", &key, Default::default())
                .await
                .unwrap();
            let channel = ssh::app(&handle).await.unwrap();
            channel.data(&b"o"[..]).await.unwrap();
            for _ in 0..9 {
                channel.data(&b"+"[..]).await.unwrap();
            }
            visitors.push((handle, channel));
        }
        let began = Instant::now();
        let mut peak = resident();
        let mut forwarded = Instant::now();
        while held() < held_before + 96 * MIB {
            assert!(began.elapsed() < LIMIT, "the sessions never held 96 MiB");
            let forward = forwarded.elapsed() >= Duration::from_secs(1);
            for (_, channel) in &mut visitors {
                while let Ok(Some(_)) = tokio::time::timeout(Duration::ZERO, channel.wait()).await {
                }
                if forward {
                    channel.data(&b"f"[..]).await.unwrap();
                }
            }
            if forward {
                forwarded = Instant::now();
            }
            peak = peak.max(resident());
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        for (handle, channel) in visitors {
            channel.eof().await.unwrap();
            handle
                .disconnect(russh::Disconnect::ByApplication, "", "en")
                .await
                .unwrap();
        }
        peak
    });
    assert!(
        peak >= resident_before + 16 * MIB,
        "resident {resident_before} before, at the peak {peak}"
    );

    // nothing leaked: what the sessions held is freed
    eventually("the sessions' memory still held", || {
        held() <= held_before + MIB
    });
    // and it went back to the system at once, not into the allocator's keeping (mimalloc
    // would give it back later, when a thread of this process allocates or collects), nor
    // into stacks kept of ended threads, the runtime's workers' pages and glibc's arenas
    // (1.0 to 1.1 MiB above before in the runs of docs/src/serve.md, 1.7 to 1.8 MiB with
    // those kept)
    std::thread::sleep(Duration::from_secs(1));
    let after = resident();
    assert!(
        after <= resident_before + MIB * 7 / 5,
        "resident {resident_before} before, {peak} at the peak, {after} 1 s after the sessions' \
         memory was freed"
    );
}

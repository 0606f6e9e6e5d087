//! The server's memory given back to the system when its sessions end (issue 23): a fast
//! session holds hundreds of MiB (its history, replays, the models it learns), and a demo
//! host should not stay at the peak of its busiest minute.
//!
//! The sessions leak nothing: after 8 fast sessions ended, the bytes the server's code
//! holds (by the allocator's count, `serve_attack memory`) were 0.1 MiB, as before them.
//! What stayed resident was memory kept for later by the allocators and by glibc's
//! threads, each seen in a diff of `/proc/PID/smaps` before and after the sessions:
//! - transparent huge pages: mimalloc asks for them on its arenas, and the kernel fills
//!   the 2 MiB around any page in use, so that the resident set of an idle server grew
//!   after its sessions ended (72 MiB 5 s after, 120 MiB a minute after);
//! - purges that are only scheduled: mimalloc gives freed pages back a second after they
//!   are freed, but looks for expired delays only when a thread allocates or collects,
//!   and an idle server does neither (with the huge pages off, 31 MiB stayed resident);
//! - the pages the runtime's two workers kept in their own heaps (they free the
//!   connections' buffers and the frames, and never collect): 948 KiB of mimalloc's arena;
//! - the stacks glibc keeps of ended threads for later ones (each session's, each model
//!   learner's), 24 KiB resident each: 384 KiB after 8 sessions;
//! - the workers' stacks, touched once as deep as a key exchange goes: 176 KiB;
//! - one glibc arena for each thread that called malloc (the C libraries), 140 KiB.
//!
//! So the server turns the huge pages off for itself, has freed pages purged at once,
//! caps glibc at one arena, runs each session on a stack larger than glibc's cache of
//! stacks (so that it is unmapped when the session ends, [`SESSION_STACK`]), and has each
//! worker give back its pages and the unused part of its stack when it goes idle after a
//! session ended ([`on_park`]). With all of it, what stays after 8 fast sessions is the
//! program's code read in (0.9 to 1.8 MiB of file-backed pages, shared with the page
//! cache) and 0.4 to 0.6 MiB of anonymous memory (mimalloc's pages that blocks in use pin,
//! its metadata, the workers' frames); a second round of 8 adds nothing. The `sorter`
//! binary's other commands keep mimalloc's and glibc's defaults: they end when their work
//! does.

// mimalloc's option numbers (its `mi_option_t`, version 3 as libmimalloc-sys bundles it;
// the crate names only the older options).
const MI_OPTION_PURGE_DELAY: i32 = 15;
const MI_OPTION_ALLOW_THP: i32 = 43;

/// The stack of a session's thread: larger than glibc's cache of ended threads' stacks
/// (40 MiB unless `glibc.pthread.stack_cache_size` says otherwise), so that when a
/// session's thread ends, glibc unmaps its stack instead of keeping it for a later
/// thread, and unmaps the other stacks it kept on the way (the model learners' threads).
/// With std's 2 MiB, glibc kept every ended session's and learner's stack, 24 KiB
/// resident each: 384 KiB after 8 fast sessions. Only the pages a session touches are
/// resident; the rest is address space.
pub const SESSION_STACK: usize = 48 << 20;

unsafe extern "C" {
    fn mi_collect(force: bool);
    fn mi_option_set(option: i32, value: std::ffi::c_long);
}

/// Sets the process's allocation up for serving: no transparent huge pages (so that the
/// resident set is what is in use) and freed pages given back at once. Called once when
/// the server starts, before any session.
/// Huge pages the process took before the call stay (4 MiB at the start).
pub fn for_serving() {
    // the binary's global allocator; linked in whatever the allocator in use
    use mimalloc as _;
    // SAFETY: mi_option_set stores a number in mimalloc's table of options; these two
    // are read when pages are freed or mapped, which is safe to change while it runs.
    unsafe {
        mi_option_set(MI_OPTION_PURGE_DELAY, 0);
        mi_option_set(MI_OPTION_ALLOW_THP, 0);
    }
    #[cfg(target_os = "linux")]
    // SAFETY: prctl with PR_SET_THP_DISABLE only sets a flag of this process; it takes
    // no pointers. mimalloc does the same at its start when its option says so.
    unsafe {
        libc::prctl(libc::PR_SET_THP_DISABLE, 1, 0, 0, 0);
    }
    // glibc's heap serves only the C libraries (TLS destructors' lists, name lookups);
    // one arena for them all, which a trim empties, rather than one per thread that
    // called malloc (16 on 2 cores: 104 KiB after 8 fast sessions)
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt sets one of glibc's malloc parameters; it takes no pointers.
    unsafe {
        libc::mallopt(libc::M_ARENA_MAX, 1);
    }
}

/// How many sessions, and connections that had one, have ended: a worker thread of the
/// server's runtime that sees the count move when it goes idle gives back what it freed
/// of theirs.
static ENDED: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// Says that a session or a connection ended, after its thread gave its memory back: the
/// runtime's workers, which freed the connection's buffers and the frames, give back
/// theirs when they next go idle.
pub fn ended() {
    ENDED.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
}

/// Called by each worker of the server's runtime when it parks (goes idle): gives back
/// the memory it freed, and the pages of its stack below the frames in use, once for each
/// new count of ended sessions, so that an idle worker keeps no pages of the sessions it
/// served, and a busy one pays for it once per ending only.
pub fn on_park() {
    thread_local! {
        static SEEN: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
    }
    let ended = ENDED.load(std::sync::atomic::Ordering::Relaxed);
    if SEEN.with(|seen| seen.replace(ended)) != ended {
        give_back();
        release_stack_below();
    }
}

/// What of the calling thread's stack stays below its frame when the rest is released:
/// room for the calls the thread makes next without faulting a page back in.
const STACK_KEPT: usize = 16 << 10;

/// Gives the pages of the calling thread's stack below its current frame (and
/// [`STACK_KEPT`]) back to the system, as glibc does for a thread that ends: a worker's
/// deepest call (a key exchange) touched them once, and a live thread keeps every page it
/// touched (124 KiB of each worker after 8 sessions, against 8 to 64 KiB before any).
/// They are no frame's: the stack grows down, and a page touched again is a zero page.
fn release_stack_below() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: pthread_getattr_np fills `attr` (destroyed after) with the calling thread's
    // stack, which pthread_attr_getstack reads into the two locals. The range given to
    // madvise lies inside that stack, below the frame of this function by STACK_KEPT:
    // no frame and no signal handler of this thread is there while it runs this code
    // (the stack grows down), and MADV_DONTNEED only lets the pages read as zero later.
    unsafe {
        let mut attr: libc::pthread_attr_t = std::mem::zeroed();
        if libc::pthread_getattr_np(libc::pthread_self(), &mut attr) != 0 {
            return;
        }
        let mut low: *mut libc::c_void = std::ptr::null_mut();
        let mut size = 0;
        let got = libc::pthread_attr_getstack(&attr, &mut low, &mut size);
        libc::pthread_attr_destroy(&mut attr);
        let page = match libc::sysconf(libc::_SC_PAGESIZE) {
            p if p > 0 => p as usize,
            _ => return,
        };
        let here = std::ptr::addr_of!(page) as usize;
        let (low, end) = (low as usize, here.saturating_sub(STACK_KEPT) & !(page - 1));
        if got == 0 && low % page == 0 && low < end && end < low + size {
            libc::madvise(low as *mut libc::c_void, end - low, libc::MADV_DONTNEED);
        }
    }
}

/// Gives the memory the calling thread freed back to the system: mimalloc's pages of this
/// thread collected and every purge due done, and glibc's heap trimmed (what the C
/// libraries allocate).
pub fn give_back() {
    use mimalloc as _;
    // SAFETY: mi_collect only frees what no allocation refers to; it takes no pointers.
    unsafe { mi_collect(true) };
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: malloc_trim returns free heap pages to the system and takes no pointers.
    unsafe {
        libc::malloc_trim(0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    unsafe extern "C" {
        fn mi_option_get(option: i32) -> std::ffi::c_long;
    }

    #[test]
    fn serve_memory_options_are_mimallocs_numbers_for_them() {
        // each option's default, which names it: a mimalloc whose numbering moved fails here
        // SAFETY: mi_option_get reads mimalloc's table of options.
        let get = |option| unsafe { mi_option_get(option) };
        assert_eq!(get(MI_OPTION_PURGE_DELAY), 1000, "purge_delay (ms)");
        assert_eq!(get(MI_OPTION_ALLOW_THP), 1, "allow_thp");
        assert_eq!(get(34), 10_000, "generic_collect, between the two");
        assert_eq!(get(MI_OPTION_ALLOW_THP + 1), 0, "minimal_purge_size, after");
    }

    /// The resident kilobytes of the mapping of this process that holds `address`, from
    /// `/proc/self/smaps`.
    fn resident_kb_around(address: usize) -> usize {
        let smaps = std::fs::read_to_string("/proc/self/smaps").unwrap();
        let mut inside = false;
        for line in smaps.lines() {
            let first = line.split_whitespace().next().unwrap_or("");
            let hex = |t: &str| usize::from_str_radix(t, 16).ok();
            if let Some((low, high)) = first.split_once('-')
                && let (Some(low), Some(high)) = (hex(low), hex(high))
            {
                inside = (low..high).contains(&address);
            } else if inside && let Some(kb) = line.strip_prefix("Rss:") {
                return kb.trim().trim_end_matches(" kB").parse().unwrap();
            }
        }
        panic!("no mapping holds {address:#x}")
    }

    /// Touches `depth` KiB of the stack below the caller's frame.
    #[inline(never)]
    fn deep(depth: usize) -> u8 {
        let page = std::hint::black_box([depth as u8; 1024]);
        match depth {
            0 => page[0],
            _ => page[1].wrapping_add(deep(depth - 1)),
        }
    }

    #[test]
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    fn serve_memory_a_threads_stack_below_its_frame_goes_back() {
        std::thread::Builder::new()
            .stack_size(8 << 20)
            .spawn(|| {
                let here = 0u8;
                let at = std::ptr::addr_of!(here) as usize;
                std::hint::black_box(deep(2048));
                let touched = resident_kb_around(at);
                release_stack_below();
                let after = resident_kb_around(at);
                assert!(
                    touched >= 2048,
                    "{touched} KiB resident after 2 MiB of calls"
                );
                assert!(
                    after <= 128,
                    "{after} KiB resident after the release ({touched} before)"
                );
                // the released pages are a stack again
                std::hint::black_box(deep(2048));
            })
            .unwrap()
            .join()
            .unwrap();
    }
}

//! The server's memory given back to the system when its sessions end (issue 23): a fast
//! session holds hundreds of MiB (its history, replays, the models it learns), and a demo
//! host should not stay at the peak of its busiest minute.
//!
//! The sessions leak nothing: after 8 fast sessions ended, the bytes the server's code
//! holds (by the allocator's count, `serve_attack memory`) were 0.1 MiB, as before them.
//! What stayed resident was memory mimalloc kept, for two reasons:
//! - transparent huge pages: mimalloc asks for them on its arenas, and the kernel fills
//!   the 2 MiB around any page in use, so that the resident set of an idle server grew
//!   after its sessions ended (72 MiB 5 s after, 120 MiB a minute after);
//! - purges that are only scheduled: mimalloc gives freed pages back a second after they
//!   are freed, but looks for expired delays only when a thread allocates or collects,
//!   and an idle server does neither (with the huge pages off, 31 MiB stayed resident).
//!
//! So the server turns the huge pages off for itself and has freed pages purged at once;
//! with both, 3 MiB of the 8 sessions' 358 MiB peak stayed (the program's code read in,
//! the stacks glibc keeps of ended threads), and a second round of 8 added nothing. The
//! `sorter` binary's other commands keep mimalloc's defaults: they end when their work
//! does.

// mimalloc's option numbers (its `mi_option_t`, version 3 as libmimalloc-sys bundles it;
// the crate names only the older options).
const MI_OPTION_PURGE_DELAY: i32 = 15;
const MI_OPTION_ALLOW_THP: i32 = 43;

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
}

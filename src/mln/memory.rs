//! How much memory the engine may plan to take: a grounding is refused before it starts
//! when its estimate is past this, whatever `--max-ground-clauses` allows, because an
//! allocation the system cannot give ends the process.

/// Three quarters of the smallest of the machine's memory and the process's limits on its
/// address space and its data (`ulimit -v`, `ulimit -d`): the rest is left to what the
/// estimates do not count (the program, its stacks, the allocator's own reserves).
pub(crate) fn memory_cap() -> f64 {
    let mut cap = physical_memory().unwrap_or(f64::INFINITY);
    for resource in [libc::RLIMIT_AS, libc::RLIMIT_DATA] {
        let mut limit = libc::rlimit {
            rlim_cur: 0,
            rlim_max: 0,
        };
        // SAFETY: getrlimit writes only the struct it is given.
        let ok = unsafe { libc::getrlimit(resource, &mut limit) } == 0;
        if ok && limit.rlim_cur != libc::RLIM_INFINITY {
            cap = cap.min(limit.rlim_cur as f64);
        }
    }
    0.75 * cap
}

/// The machine's memory in bytes, if the system says.
fn physical_memory() -> Option<f64> {
    // SAFETY: sysconf reads a system value and has no other effect.
    let (pages, size) = unsafe {
        (
            libc::sysconf(libc::_SC_PHYS_PAGES),
            libc::sysconf(libc::_SC_PAGESIZE),
        )
    };
    (pages > 0 && size > 0).then_some(pages as f64 * size as f64)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_cap_is_some_memory_and_less_than_the_machine_s() {
        let cap = super::memory_cap();
        assert!(cap > 1e6, "{cap}");
        if let Some(m) = super::physical_memory() {
            assert!(cap <= 0.75 * m);
        }
    }
}

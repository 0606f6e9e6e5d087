//! What the process does when the system refuses it memory: one line on stderr and exit
//! status 1, as for any other refusal, rather than Rust's abort with its backtrace. The
//! engine refuses work whose estimate does not fit before it starts (see `mln`'s
//! grounding and databases); this is for what no estimate foresaw.
//!
//! `set_alloc_error_hook` is not stable, so the binary's global allocator is wrapped:
//! `Exiting` passes every call to the allocator it wraps and, when one returns null,
//! writes a fixed message (the size put into a buffer on the stack: nothing is allocated
//! on the way out) and ends the process. A fallible reservation (`try_reserve`) ends it
//! too, with the same line.

use std::alloc::{GlobalAlloc, Layout};

/// A global allocator over `A` whose failures end the process with one line.
pub struct Exiting<A>(pub A);

// SAFETY: every call is passed to `A` unchanged; only a null result is acted on, and
// then the process ends without returning.
unsafe impl<A: GlobalAlloc> GlobalAlloc for Exiting<A> {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract is passed on as it is.
        non_null(unsafe { self.0.alloc(layout) }, layout.size())
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as for `alloc`.
        non_null(unsafe { self.0.alloc_zeroed(layout) }, layout.size())
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as for `alloc`.
        unsafe { self.0.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: as for `alloc`.
        non_null(unsafe { self.0.realloc(ptr, layout, new_size) }, new_size)
    }
}

/// A global allocator over `A` that counts the bytes its callers hold (allocated and not
/// yet freed). It is for measuring what a server still holds after its sessions end, beside
/// what the system sees (the resident set): the difference is memory the allocator keeps
/// for itself. Counting costs an atomic addition per call, so the `sorter` binary does not
/// count; the memory test and `serve_attack memory` do.
pub struct Counting<A> {
    inner: A,
    live: std::sync::atomic::AtomicUsize,
}

impl<A> Counting<A> {
    pub const fn new(inner: A) -> Counting<A> {
        Counting {
            inner,
            live: std::sync::atomic::AtomicUsize::new(0),
        }
    }

    /// Bytes allocated through this allocator and not yet freed.
    pub fn live(&self) -> usize {
        self.live.load(std::sync::atomic::Ordering::Relaxed)
    }

    fn counted(&self, p: *mut u8, size: usize) -> *mut u8 {
        if !p.is_null() {
            self.live
                .fetch_add(size, std::sync::atomic::Ordering::Relaxed);
        }
        p
    }
}

// SAFETY: every call is passed to `A` unchanged; the count is only added to and taken from.
unsafe impl<A: GlobalAlloc> GlobalAlloc for Counting<A> {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract is passed on as it is.
        self.counted(unsafe { self.inner.alloc(layout) }, layout.size())
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as for `alloc`.
        self.counted(unsafe { self.inner.alloc_zeroed(layout) }, layout.size())
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        self.live
            .fetch_sub(layout.size(), std::sync::atomic::Ordering::Relaxed);
        // SAFETY: as for `alloc`.
        unsafe { self.inner.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: as for `alloc`.
        let p = unsafe { self.inner.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            self.live
                .fetch_sub(layout.size(), std::sync::atomic::Ordering::Relaxed);
            self.live
                .fetch_add(new_size, std::sync::atomic::Ordering::Relaxed);
        }
        p
    }
}

/// `p`, or the end of the process when it is null (an allocation of `size` bytes failed).
fn non_null(p: *mut u8, size: usize) -> *mut u8 {
    if p.is_null() {
        let mut buf = [0u8; 128];
        let n = message(size, &mut buf);
        // SAFETY: write and _exit are async-signal-safe and allocate nothing; `buf` holds
        // `n` bytes.
        unsafe {
            libc::write(2, buf.as_ptr().cast(), n);
            libc::_exit(1);
        }
    }
    p
}

/// Writes `sorter: out of memory: an allocation of SIZE bytes failed` and a newline into
/// `buf` without allocating; returns its length.
fn message(size: usize, buf: &mut [u8; 128]) -> usize {
    let mut n = 0;
    let mut put = |bytes: &[u8]| {
        buf[n..n + bytes.len()].copy_from_slice(bytes);
        n += bytes.len();
    };
    put(b"sorter: out of memory: an allocation of ");
    let mut digits = [0u8; 20];
    let mut d = digits.len();
    let mut rest = size;
    loop {
        d -= 1;
        digits[d] = b'0' + (rest % 10) as u8;
        rest /= 10;
        if rest == 0 {
            break;
        }
    }
    put(&digits[d..]);
    put(b" bytes failed\n");
    n
}

#[cfg(test)]
mod tests {
    use super::message;

    #[test]
    fn the_line_holds_the_size_whatever_it_is() {
        for (size, shown) in [
            (0, "0"),
            (805306368, "805306368"),
            (usize::MAX, "18446744073709551615"),
        ] {
            let mut buf = [0u8; 128];
            let n = message(size, &mut buf);
            assert_eq!(
                std::str::from_utf8(&buf[..n]).unwrap(),
                format!("sorter: out of memory: an allocation of {shown} bytes failed\n")
            );
        }
    }
}

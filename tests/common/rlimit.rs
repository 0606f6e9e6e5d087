//! The limit on open files of a server started for a test or a measurement: included
//! with `#[path]` by tests/serve.rs and examples/serve_attack.rs.

use std::os::unix::process::CommandExt;
use std::process::Command;

/// The command's process starts with its limit on open files, soft and hard, at `n`
/// (as under `ulimit -n n`).
pub fn limit_open_files(command: &mut Command, n: u64) {
    let limit = libc::rlimit {
        rlim_cur: n,
        rlim_max: n,
    };
    // SAFETY: setrlimit is async-signal-safe and reads only `limit`, a copy moved into
    // the closure.
    unsafe {
        command.pre_exec(move || match libc::setrlimit(libc::RLIMIT_NOFILE, &limit) {
            0 => Ok(()),
            _ => Err(std::io::Error::last_os_error()),
        });
    }
}

//! Keeps the signal handlers of the host process (Python's) in place.
//!
//! iceoryx2 installs handlers of its own for SIGINT, SIGTERM, SIGTSTP and nine other non-fatal
//! signals the first time it needs its signal singleton, e.g. when it zeroes a new shared
//! memory segment (to catch a fault there). In a Python process that silently swallows Ctrl-C:
//! Python's handler never runs, so neither a wait nor plain Python code can be interrupted.
//! [`keep_host_handlers`] makes iceoryx2 create that singleton once, up front, and puts the
//! previous handlers back; the singleton is never created again, so they stay. The server
//! (`run_server`) does not call it: there iceoryx2's handling of SIGINT/SIGTERM is the shutdown.

use std::sync::Once;

/// The signals iceoryx2's singleton takes over (its `NonFatalFetchableSignal` set).
const TAKEN: [libc::c_int; 12] = [
    libc::SIGCONT,
    libc::SIGABRT,
    libc::SIGINT,
    libc::SIGQUIT,
    libc::SIGTERM,
    libc::SIGTSTP,
    libc::SIGTTIN,
    libc::SIGTTOU,
    libc::SIGUSR1,
    libc::SIGPROF,
    libc::SIGURG,
    libc::SIGVTALRM,
];

/// Lets iceoryx2 set up its signal handling now and restores the handlers it replaced; once
/// per process, before the first client connects.
pub fn keep_host_handlers() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // SAFETY: sigaction with a valid signal number and valid pointers only reads and writes
        // the given structs; zeroed sigaction structs are valid.
        unsafe {
            let mut saved: [libc::sigaction; TAKEN.len()] = std::mem::zeroed();
            for (sig, old) in TAKEN.iter().zip(saved.iter_mut()) {
                libc::sigaction(*sig, std::ptr::null(), old);
            }
            let _ = iceoryx2_bb_posix::signal::SignalHandler::last_signal();
            for (sig, old) in TAKEN.iter().zip(saved.iter()) {
                libc::sigaction(*sig, old, std::ptr::null_mut());
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    extern "C" fn host_handler(_: libc::c_int) {}

    fn handler_of(sig: libc::c_int) -> libc::sighandler_t {
        // SAFETY: as above
        unsafe {
            let mut cur: libc::sigaction = std::mem::zeroed();
            libc::sigaction(sig, std::ptr::null(), &mut cur);
            cur.sa_sigaction
        }
    }

    #[test]
    fn iceoryx2_keeps_its_hands_off_the_host_handlers() {
        // SAFETY: as above
        unsafe {
            let mut act: libc::sigaction = std::mem::zeroed();
            act.sa_sigaction = host_handler as *const () as libc::sighandler_t;
            libc::sigaction(libc::SIGUSR1, &act, std::ptr::null_mut());
        }
        let host = handler_of(libc::SIGUSR1);
        keep_host_handlers();
        assert_eq!(handler_of(libc::SIGUSR1), host, "iceoryx2 replaced the host's SIGUSR1 handler");
        // later uses of iceoryx2's singleton (as when it zeroes a segment) change nothing
        let _ = iceoryx2_bb_posix::signal::SignalHandler::last_signal();
        assert_eq!(handler_of(libc::SIGUSR1), host);
    }
}

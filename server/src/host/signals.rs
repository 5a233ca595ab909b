//! A sticky record of SIGINT/SIGTERM, chained in front of iceoryx2's own handlers.
//!
//! Why: iceoryx2 keeps only the last signal in one slot, which a later signal (SIGCONT right
//! after a SIGTERM) overwrites and which it clears whenever it zeroes new shared memory (a new
//! client's connection); a termination signal that came while the server was busy serving
//! could then be lost, and the server ran on. The handler only sets an atomic flag and calls
//! the handler it replaced (iceoryx2's), so the WaitSet still sees the signal as before.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Once;

static REQUESTED: AtomicBool = AtomicBool::new(false);
static PREVIOUS: [AtomicUsize; 2] = [AtomicUsize::new(0), AtomicUsize::new(0)];
const SIGNALS: [libc::c_int; 2] = [libc::SIGINT, libc::SIGTERM];

extern "C" fn handler(sig: libc::c_int) {
    REQUESTED.store(true, Ordering::SeqCst);
    let i = usize::from(sig == libc::SIGTERM);
    let prev = PREVIOUS[i].load(Ordering::SeqCst);
    if prev != libc::SIG_DFL && prev != libc::SIG_IGN && prev != handler as *const () as usize {
        // SAFETY: `prev` is the plain (non-SA_SIGINFO, checked at install) handler that was
        // installed for `sig`; calling it with the signal number is what the kernel would do.
        let f: extern "C" fn(libc::c_int) = unsafe { std::mem::transmute(prev) };
        f(sig);
    }
}

/// Installs the handler in front of the current ones (iceoryx2's), once per process.
pub(super) fn install() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        for (i, sig) in SIGNALS.iter().enumerate() {
            // SAFETY: sigaction with a valid signal number and valid pointers only reads and
            // writes the given structs; a zeroed sigaction is valid.
            unsafe {
                let mut old: libc::sigaction = std::mem::zeroed();
                libc::sigaction(*sig, std::ptr::null(), &mut old);
                if old.sa_flags & libc::SA_SIGINFO != 0 {
                    continue; // not a handler we can chain to; keep iceoryx2's alone
                }
                PREVIOUS[i].store(old.sa_sigaction, Ordering::SeqCst);
                let mut new = old;
                new.sa_sigaction = handler as *const () as usize;
                libc::sigaction(*sig, &new, std::ptr::null_mut());
            }
        }
    });
}

/// True once SIGINT or SIGTERM arrived after [`install`].
pub(super) fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}

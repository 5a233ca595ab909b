//! Keeping the GIL through a quick call: the one-env step answers in ~3 us, and letting the GIL
//! go and taking it back costs ~60 ns of that (two pthread mutex round trips in CPython 3.11).
//!
//! `held_while_quick` (`session.rs`) runs a backend call with the GIL held and *arms* this
//! thread: the server client calls its slow hook ([`release_if_armed`], installed by
//! `remote.rs`) once a call's answer has not come within `wmr_server::client::QUICK_POLLS` polls (~7 us), and the
//! GIL is let go there, for the rest of the wait, as [`crate::session`]'s `without_gil` would
//! have from the start. Other Python threads therefore wait at most those few microseconds
//! for a slow answer, and a slow call waits as before (Ctrl-C included: the wait hook takes the
//! GIL back for its signal check through [`reattached`]).
//!
//! The GIL is let go with `PyEval_SaveThread` rather than pyo3's `detach`, which only takes a
//! closure: pyo3 still counts the GIL as held meanwhile, so nothing in the released window may
//! touch Python objects. That window holds only the client's wait (Rust) and the wait hook,
//! which [`reattached`] gives the GIL back to first; [`Armed`]'s drop takes it back on every
//! way out, a panic included.

use pyo3::ffi;
use std::cell::Cell;

thread_local! {
    /// True while this thread runs a call under `held_while_quick` (`session.rs`).
    static ARMED: Cell<bool> = const { Cell::new(false) };
    /// The thread state saved by [`release_if_armed`], while the GIL is let go.
    static RELEASED: Cell<*mut ffi::PyThreadState> = const { Cell::new(std::ptr::null_mut()) };
}

/// Arms the thread for one call; on drop takes the GIL back if the call let it go.
pub struct Armed {
    /// Not `Send`: it must drop on the thread that armed.
    _thread: std::marker::PhantomData<*mut ()>,
}

impl Armed {
    /// Arms this thread. The caller holds the GIL.
    pub fn new(_py: pyo3::Python<'_>) -> Self {
        ARMED.with(|a| a.set(true));
        Self { _thread: std::marker::PhantomData }
    }
}

impl Drop for Armed {
    fn drop(&mut self) {
        ARMED.with(|a| a.set(false));
        let ts = RELEASED.with(|r| r.replace(std::ptr::null_mut()));
        if !ts.is_null() {
            // SAFETY: `ts` is this thread's state, saved by `release_if_armed` on this thread
            unsafe { ffi::PyEval_RestoreThread(ts) };
        }
    }
}

/// The client's slow hook: lets the GIL go if this thread is armed and still holds it; does
/// nothing in a call that runs with the GIL released already (`without_gil`).
pub fn release_if_armed() {
    if ARMED.with(Cell::get) && RELEASED.with(|r| r.get().is_null()) {
        // SAFETY: an armed thread holds the GIL (held by `held_while_quick`'s caller) and
        // touches no Python object until `Armed` drops or `reattached` takes it back
        let ts = unsafe { ffi::PyEval_SaveThread() };
        RELEASED.with(|r| r.set(ts));
    }
}

/// Runs `f` (which may use Python through `Python::attach`) with the GIL back if
/// [`release_if_armed`] let it go, letting it go again after; else just runs `f`.
pub fn reattached<T>(f: impl FnOnce() -> T) -> T {
    let ts = RELEASED.with(|r| r.replace(std::ptr::null_mut()));
    if ts.is_null() {
        return f();
    }
    // SAFETY: `ts` is this thread's saved state; the GIL is let go again below before the
    // wait goes on, and the state saved again for `Armed`'s drop
    unsafe { ffi::PyEval_RestoreThread(ts) };
    struct Again;
    impl Drop for Again {
        fn drop(&mut self) {
            // SAFETY: this thread holds the GIL, taken back just above
            let ts = unsafe { ffi::PyEval_SaveThread() };
            RELEASED.with(|r| r.set(ts));
        }
    }
    let _again = Again;
    f()
}

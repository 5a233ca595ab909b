//! The server's round policy, apart from the transport so that it can be tested with a fake
//! one: which pending request is answered when.
//!
//! A round answers its first request as soon as it has it (a lone client, the common case,
//! waits for no look at the other client slots: iceoryx2 scans all of them),
//! then receives every other pending request and answers them in that order. Each client waits
//! for each answer, so it has at most one request in flight; the first client's next request,
//! if it comes while the round is being received, is carried over and is the next round's
//! first. So every client with a request pending is answered once before any is answered
//! twice, whatever the request rates, even though iceoryx2 receives from the client slots in a
//! fixed order (the lowest slot first): answering that request at the end of the round instead
//! would let the lowest-slot client be answered twice in a row, last in one round and first in
//! the next, while the others wait.

/// What a round needs of the transport.
pub trait RoundIo {
    /// A received request.
    type Request;
    /// The next pending request, if any.
    fn receive(&mut self) -> Option<Self::Request>;
    /// Answers `req` (and wakes its client).
    fn answer(&mut self, req: Self::Request);
    /// The client that sent `req`.
    fn origin(req: &Self::Request) -> u128;
}

/// The rounds of a server: the reused buffer of a round's requests and the request carried
/// over to the next round.
pub struct Rounds<R> {
    round: Vec<R>,
    carried: Option<R>,
}

/// Empty rounds without a buffer (a placeholder while a round is served).
impl<R> Default for Rounds<R> {
    fn default() -> Self {
        Self { round: Vec::new(), carried: None }
    }
}

impl<R> Rounds<R> {
    /// Rounds that receive at most `capacity` requests after their first (so a round is
    /// bounded even if requests keep coming); the server's client slot count.
    pub fn with_capacity(capacity: usize) -> Self {
        Self { round: Vec::with_capacity(capacity.max(1)), carried: None }
    }

    /// Whether a request was carried over: the next round must be served at once, since the
    /// transport no longer reports it as pending.
    pub fn has_carried(&self) -> bool {
        self.carried.is_some()
    }

    /// Serves one round over `io` (see the module doc).
    pub fn serve<T: RoundIo<Request = R>>(&mut self, io: &mut T) {
        let Some(first) = self.carried.take().or_else(|| io.receive()) else { return };
        let first_origin = T::origin(&first);
        io.answer(first);
        while self.round.len() < self.round.capacity() {
            let Some(r) = io.receive() else { break };
            if self.carried.is_none() && T::origin(&r) == first_origin {
                self.carried = Some(r);
            } else {
                self.round.push(r);
            }
        }
        for req in self.round.drain(..) {
            io.answer(req);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The order in which a fake transport receives the pending requests.
    #[derive(Clone, Copy, Debug)]
    enum Scan {
        /// The lowest client slot first, as iceoryx2 does (a fixed scan of its connections).
        LowestSlot,
        /// The highest first.
        HighestSlot,
        /// In the order they were sent.
        Arrival,
    }

    /// A fake transport of clients that each send their next request the moment they are
    /// answered (flat out, faster than any round).
    struct FlatOut {
        /// Pending requests by client, in the order they were sent.
        pending: Vec<u128>,
        scan: Scan,
        /// Every answer, in order.
        answered: Vec<u128>,
        /// Whether an answered client sends its next request.
        resend: bool,
    }

    impl FlatOut {
        fn new(clients: u128, scan: Scan) -> Self {
            Self { pending: (0..clients).collect(), scan, answered: Vec::new(), resend: true }
        }
    }

    impl RoundIo for FlatOut {
        type Request = u128;
        fn receive(&mut self) -> Option<u128> {
            let i = match self.scan {
                Scan::LowestSlot => (0..self.pending.len()).min_by_key(|&i| self.pending[i])?,
                Scan::HighestSlot => (0..self.pending.len()).max_by_key(|&i| self.pending[i])?,
                Scan::Arrival => (!self.pending.is_empty()).then_some(0)?,
            };
            Some(self.pending.remove(i))
        }
        fn answer(&mut self, req: u128) {
            self.answered.push(req);
            if self.resend {
                self.pending.push(req);
            }
        }
        fn origin(req: &u128) -> u128 {
            *req
        }
    }

    /// Every `clients` answers in a row go to `clients` different clients: no client is
    /// answered twice while another waits, whatever the scan order, for rounds that can hold
    /// every client (the server's hold one request per client slot).
    #[test]
    fn each_waiting_client_is_answered_before_any_is_answered_twice() {
        for scan in [Scan::LowestSlot, Scan::HighestSlot, Scan::Arrival] {
            for (clients, capacity) in [(1, 1), (2, 1), (4, 3), (4, 128), (16, 15), (16, 128)] {
                let mut io = FlatOut::new(clients, scan);
                let mut rounds = Rounds::with_capacity(capacity);
                for _ in 0..50 {
                    rounds.serve(&mut io);
                }
                let (a, c) = (&io.answered, clients as usize);
                assert!(a.len() >= 49 * c, "{scan:?}, {clients} clients: only {} answers", a.len());
                for w in a.windows(c) {
                    let mut seen = w.to_vec();
                    seen.sort_unstable();
                    seen.dedup();
                    assert_eq!(
                        seen.len(),
                        c,
                        "{scan:?}, {clients} clients, capacity {capacity}: a client answered twice in \
                         {w:?} while another waited; answers {a:?}"
                    );
                }
            }
        }
    }

    /// A round with nothing pending answers nothing; a lone request is answered at once, and
    /// its client's next request, sent while the round is received, first in the next round.
    #[test]
    fn a_lone_client_is_answered_at_once_and_its_next_request_is_carried() {
        let mut io = FlatOut::new(0, Scan::LowestSlot);
        let mut rounds = Rounds::with_capacity(4);
        rounds.serve(&mut io);
        assert!(io.answered.is_empty() && !rounds.has_carried());
        io.pending.push(7);
        rounds.serve(&mut io);
        assert_eq!(io.answered, [7], "a lone request is answered in its round");
        assert!(rounds.has_carried(), "its next request, sent at once, is carried to the next round");
        io.resend = false;
        rounds.serve(&mut io);
        assert_eq!(io.answered, [7, 7], "and answered first there");
        assert!(!rounds.has_carried());
        rounds.serve(&mut io);
        assert_eq!(io.answered, [7, 7], "nothing is left");
    }
}

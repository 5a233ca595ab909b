//! Adaptive spin-then-block waiting.
//!
//! Why: a blocking wake-up through an iceoryx2 event costs tens of times what polling shared
//! memory takes to see a message, so a request/response round trip that blocks on both sides
//! costs far more than one that spins (`docs/wait-strategy.md` has the figures). Spinning
//! forever would burn a core while idle, so each waiter polls for at most a *budget*, then
//! blocks on its event:
//!
//! * the budget starts at `max` and grows back to `max` whenever a message arrived within the
//!   window (spinning paid off, or would have: the gap after blocking was below `max`);
//! * it halves after every spin that ran out without a message (the peer is slow, e.g. a Python
//!   policy between steps), down to `min`, so a mostly idle peer costs almost no CPU;
//! * each poll yields the CPU (`sched_yield`), so with more runnable processes than cores
//!   (64 clients on 2 vCPUs) spinning waiters hand the core to the server instead of fighting
//!   it.
//!
//! When nothing is asked of the server, it blocks in its `WaitSet` and uses no CPU (measured:
//! see `docs/wait-strategy.md`, produced by `wmr-server bench`).

use std::time::{Duration, Instant};

/// Spin budget that adapts to how soon the awaited message tends to arrive.
#[derive(Debug, Clone)]
pub struct AdaptiveSpin {
    budget: Duration,
    min: Duration,
    max: Duration,
    /// How long the last spin that ran out lasted.
    spun: Duration,
}

impl AdaptiveSpin {
    /// A budget between `min` and `max`, starting at `max`. `max == 0` disables spinning.
    pub fn new(min: Duration, max: Duration) -> Self {
        let min = min.min(max);
        Self { budget: max, min, max, spun: Duration::ZERO }
    }

    /// The current budget.
    pub fn budget(&self) -> Duration {
        self.budget
    }

    /// Polls `ready` until it returns `Some` or the budget runs out, yielding between polls.
    /// Adapts the budget to the outcome.
    pub fn spin<T>(&mut self, mut ready: impl FnMut() -> Option<T>) -> Option<T> {
        if self.budget.is_zero() {
            return None;
        }
        let start = Instant::now();
        loop {
            if let Some(v) = ready() {
                self.budget = self.max;
                return Some(v);
            }
            if start.elapsed() >= self.budget {
                self.spun = self.budget;
                self.budget = (self.budget / 2).max(self.min);
                return None;
            }
            std::thread::yield_now();
        }
    }

    /// Tells the budget how long the waiter blocked after its spin ran out: when a spin of
    /// `max` would have caught the message, spin that long again. A peer slower than `max` keeps
    /// the budget shrinking, so it is not spun for in vain on every message.
    pub fn blocked_for(&mut self, waited: Duration) {
        if self.spun + waited < self.max {
            self.budget = self.max;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn budget_adapts() {
        let max = Duration::from_micros(400);
        let mut s = AdaptiveSpin::new(Duration::from_micros(10), max);
        assert_eq!(s.spin(|| Some(3)), Some(3));
        assert_eq!(s.budget(), max);
        assert_eq!(s.spin(|| None::<()>), None);
        assert_eq!(s.budget(), max / 2);
        for _ in 0..20 {
            s.spin(|| None::<()>);
        }
        assert_eq!(s.budget(), Duration::from_micros(10));
        s.blocked_for(Duration::from_secs(1));
        assert_eq!(s.budget(), Duration::from_micros(10));
        s.blocked_for(Duration::from_micros(5));
        assert_eq!(s.budget(), max);
        // a peer a little slower than max: spinning max would not have caught it, keep shrinking
        assert_eq!(s.spin(|| None::<()>), None);
        assert_eq!(s.budget(), max / 2);
        s.blocked_for(max / 4);
        assert_eq!(s.budget(), max / 2);
        let mut off = AdaptiveSpin::new(Duration::ZERO, Duration::ZERO);
        assert_eq!(off.spin(|| Some(1)), None);
    }
}

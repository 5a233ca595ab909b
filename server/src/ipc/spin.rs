//! Adaptive spin-then-block waiting.
//!
//! Why: on these 2-vCPU VMs a blocking wake-up through an iceoryx2 event costs 55-90 us when
//! the peer runs on the other vCPU (8-10 us on the same one), while polling shared memory sees a
//! message after 1-2.5 us. A request/response round trip that blocks on both sides therefore
//! costs ~150 us, one that spins ~5 us. Spinning forever would burn a core while idle, so each
//! waiter polls for at most a *budget*, then blocks on its event:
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

/// How long a waiter sleeps before it starts to poll for an answer it knows to be slow.
///
/// Why: a big batch step takes the server hundreds of microseconds on every core it has; a
/// client that polls all that time (even yielding) holds a share of a core, and on 2 vCPUs the
/// server's second stepping thread then runs at about half speed (measured: 4,096 envs, client
/// 0.70 cores, server 1.28 of 2). The answer times of the same request kind and session repeat,
/// so the waiter sleeps through most of the shortest of the recent ones and polls only for the
/// rest. It never sleeps past an answer that comes as fast as any of the last [`Self::KEEP`].
#[derive(Debug, Clone, Default)]
pub struct Doze {
    /// Recent answer times per (request kind, session): a ring of the last [`Self::KEEP`].
    recent: Vec<((u32, u64), [Duration; Doze::KEEP], usize)>,
}

impl Doze {
    /// Answer times remembered per request kind and session.
    pub const KEEP: usize = 8;
    /// Share of the shortest recent answer time slept through.
    const SHARE: f64 = 0.75;
    /// Taken off the sleep for the kernel's timer slack (50 us by default on Linux), which may
    /// end a sleep that much late.
    const SLACK: Duration = Duration::from_micros(60);
    /// Shorter sleeps are not worth their wake-up.
    const MIN_SLEEP: Duration = Duration::from_micros(40);
    /// Sessions remembered; the oldest is forgotten beyond it.
    const SESSIONS: usize = 16;

    /// How long to sleep before polling for the answer to a request of `kind` on `session`:
    /// zero until [`Self::KEEP`] answers were timed, or when the shortest of them is short.
    pub fn sleep_for(&self, kind: u32, session: u64) -> Duration {
        let Some((_, times, _)) = self.recent.iter().find(|(k, ..)| *k == (kind, session)) else {
            return Duration::ZERO;
        };
        let shortest = times.iter().min().copied().unwrap_or_default();
        let sleep = shortest.mul_f64(Self::SHARE).saturating_sub(Self::SLACK);
        if sleep < Self::MIN_SLEEP {
            Duration::ZERO
        } else {
            sleep
        }
    }

    /// Records that a request of `kind` on `session` was answered `took` after it was sent.
    pub fn answered(&mut self, kind: u32, session: u64, took: Duration) {
        let key = (kind, session);
        let Some(i) = self.recent.iter().position(|(k, ..)| *k == key) else {
            if self.recent.len() == Self::SESSIONS {
                self.recent.remove(0);
            }
            // until KEEP answers are in, the unfilled slots read as zero: no sleep
            let mut times = [Duration::ZERO; Self::KEEP];
            times[0] = took;
            self.recent.push((key, times, 1));
            return;
        };
        let (_, times, next) = &mut self.recent[i];
        times[*next % Self::KEEP] = took;
        *next += 1;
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

    #[test]
    fn doze_sleeps_through_most_of_the_shortest_recent_answer() {
        let us = Duration::from_micros;
        let mut d = Doze::default();
        for _ in 0..Doze::KEEP - 1 {
            d.answered(3, 7, us(600));
        }
        assert_eq!(d.sleep_for(3, 7), Duration::ZERO, "not before KEEP answers");
        d.answered(3, 7, us(600));
        assert_eq!(d.sleep_for(3, 7), us(450 - 60));
        assert_eq!(d.sleep_for(3, 8), Duration::ZERO, "per session");
        assert_eq!(d.sleep_for(2, 7), Duration::ZERO, "per kind");
        d.answered(3, 7, us(200)); // one fast answer among the recent ones caps the sleep
        assert_eq!(d.sleep_for(3, 7), us(150 - 60));
        d.answered(3, 7, us(100));
        assert_eq!(d.sleep_for(3, 7), Duration::ZERO, "short answers: poll at once");
        for _ in 0..Doze::KEEP {
            d.answered(3, 7, us(1000));
        }
        assert_eq!(d.sleep_for(3, 7), us(750 - 60), "the fast ones age out");
        for s in 0..40 {
            d.answered(1, s, us(5));
        }
        assert!(d.recent.len() <= Doze::SESSIONS);
    }
}

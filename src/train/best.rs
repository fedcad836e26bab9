//! Each option's best network so far, by how often its recent calls reached the subgoal.
//!
//! Why: an option's DQN can learn its subgoal and then lose it again (options.csv shows the
//! door option at 65% of calls reached in one window, 20% in a later one), so the network a
//! run ends with is not its best. After every call the option's success rate over its last
//! [`WINDOW`] calls is compared with its best so far; at least as good (the later network
//! wins ties) means the current network is kept aside. `hsg eval --best` plays those.
//! The rates are a function of the run's option calls alone, so a resumed run rebuilds them
//! from the checkpoint's calls and reads the kept networks back.

use std::collections::VecDeque;

/// Calls an option's success rate is taken over; options called fewer times keep none.
pub const WINDOW: usize = 100;

/// The success-rate bookkeeping of every option.
#[derive(Debug, Clone, PartialEq)]
pub struct BestNetworks {
    recent: Vec<VecDeque<bool>>,
    best: Vec<Option<f64>>,
}

impl BestNetworks {
    /// For `options` options, none called yet.
    pub fn new(options: usize) -> Self {
        BestNetworks { recent: vec![VecDeque::with_capacity(WINDOW + 1); options], best: vec![None; options] }
    }

    /// Records that a call of `option` reached its subgoal or not; true when the option's
    /// current network is now its best (keep a copy).
    pub fn record(&mut self, option: usize, reached: bool) -> bool {
        let recent = &mut self.recent[option];
        recent.push_back(reached);
        if recent.len() > WINDOW {
            recent.pop_front();
        }
        if recent.len() < WINDOW {
            return false;
        }
        let rate = recent.iter().filter(|&&r| r).count() as f64 / WINDOW as f64;
        if self.best[option].is_some_and(|b| rate < b) {
            return false;
        }
        self.best[option] = Some(rate);
        true
    }

    /// The success rate of `option` over its last calls, up to [`WINDOW`] of them (none before
    /// its first call).
    pub fn recent_rate(&self, option: usize) -> Option<f64> {
        let recent = &self.recent[option];
        (!recent.is_empty()).then(|| recent.iter().filter(|&&r| r).count() as f64 / recent.len() as f64)
    }

    /// The best success rate of `option` so far (none before [`WINDOW`] calls).
    pub fn best_rate(&self, option: usize) -> Option<f64> {
        self.best[option]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_best_window_is_kept_and_ties_go_to_the_later_network() {
        let mut b = BestNetworks::new(2);
        // 99 calls: no rate yet.
        for i in 0..99 {
            assert!(!b.record(0, i % 2 == 0));
        }
        assert_eq!(b.best_rate(0), None);
        assert_eq!(b.recent_rate(0), Some(50.0 / 99.0));
        assert_eq!(b.recent_rate(1), None);
        // The 100th: 50 of 100 reached (calls 0, 2, .., 98).
        assert!(b.record(0, false));
        assert_eq!(b.best_rate(0), Some(0.5));
        // The window slides: call 0 (reached) leaves, a miss comes: 49%, not kept.
        assert!(!b.record(0, false));
        assert_eq!(b.best_rate(0), Some(0.5));
        // Call 1 (a miss) leaves, a hit comes: 50% again, a tie: the later network is kept.
        assert!(b.record(0, true));
        // Another option's calls are its own.
        assert!(!b.record(1, true));
        assert_eq!(b.best_rate(1), None);
    }
}

//! Replay memory of the option learners, with the paper's experience sharing: when the agent
//! reaches another option's subgoal, the steps since the last subgoal reached (of any option)
//! are added to that option's buffer too, with that option's intrinsic rewards.

use std::collections::VecDeque;

/// One step as an option learns from it.
#[derive(Debug, Clone, PartialEq)]
pub struct Experience {
    /// Observation before the action.
    pub observation: Vec<f64>,
    /// The primitive action.
    pub action: usize,
    /// The option's intrinsic reward.
    pub reward: f64,
    /// Observation after the action.
    pub next_observation: Vec<f64>,
    /// The option ended here (its subgoal reached, or the episode over).
    pub done: bool,
}

/// A fixed-capacity ring buffer; the oldest experience goes first.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayBuffer {
    capacity: usize,
    items: VecDeque<Experience>,
}

impl ReplayBuffer {
    /// An empty buffer of `capacity` (the paper: 200,000 per option).
    pub fn new(capacity: usize) -> Self {
        ReplayBuffer { capacity: capacity.max(1), items: VecDeque::with_capacity(capacity.min(1 << 16)) }
    }

    /// Adds one experience, dropping the oldest when full.
    pub fn push(&mut self, e: Experience) {
        if self.items.len() == self.capacity {
            self.items.pop_front();
        }
        self.items.push_back(e);
    }

    /// Number of experiences held.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Experience `i`, oldest first.
    pub fn get(&self, i: usize) -> Option<&Experience> {
        self.items.get(i)
    }

    /// Experience `i` seen `n` steps ahead ([`multi_step`]).
    pub fn multi_step(&self, i: usize, n: usize, gamma: f64) -> Option<MultiStep<'_>> {
        multi_step(|j| self.items.get(j), i, n, gamma)
    }
}

/// Experience `i` seen `n` steps ahead: the discounted rewards of up to `n` steps from it, the
/// observation to bootstrap from and its discount (zero when the option ended on the way).
#[derive(Debug, Clone, PartialEq)]
pub struct MultiStep<'a> {
    /// Experience `i` itself (its observation and action are what the target is for).
    pub start: &'a Experience,
    /// The sum of gamma^k r_(i+k) over the steps taken.
    pub reward: f64,
    /// The observation after the last step taken.
    pub next_observation: &'a [f64],
    /// gamma^(steps taken), or 0 when the last step taken ended the option.
    pub discount: f64,
}

/// The `n`-step view of experience `i` of `get`'s sequence. Steps are taken while each one
/// continues the last (its observation is the last one's next observation: the buffers hold
/// an option's own calls and other options' shared segments one after another) and none ended
/// the option; `n = 1` is the one-step target.
pub fn multi_step<'a>(
    get: impl Fn(usize) -> Option<&'a Experience>,
    i: usize,
    n: usize,
    gamma: f64,
) -> Option<MultiStep<'a>> {
    let first = get(i)?;
    let (mut reward, mut discount, mut last) = (first.reward, gamma, first);
    for k in 1..n {
        if last.done {
            break;
        }
        match get(i + k) {
            Some(e) if e.observation == last.next_observation => {
                reward += discount * e.reward;
                discount *= gamma;
                last = e;
            }
            _ => break,
        }
    }
    Some(MultiStep {
        start: first,
        reward,
        next_observation: &last.next_observation,
        discount: if last.done { 0.0 } else { discount },
    })
}

/// A raw step, before an option's reward is attached.
#[derive(Debug, Clone, PartialEq)]
struct RawStep {
    observation: Vec<f64>,
    action: usize,
    next_observation: Vec<f64>,
}

/// The steps since the last subgoal was reached, for sharing.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SharedSegment {
    steps: Vec<RawStep>,
}

impl SharedSegment {
    /// Records a step.
    pub fn record(&mut self, observation: &[f64], action: usize, next_observation: &[f64]) {
        self.steps.push(RawStep {
            observation: observation.to_vec(),
            action,
            next_observation: next_observation.to_vec(),
        });
    }

    /// Steps recorded.
    pub fn len(&self) -> usize {
        self.steps.len()
    }

    /// True when nothing is recorded.
    pub fn is_empty(&self) -> bool {
        self.steps.is_empty()
    }

    /// The last step reached the subgoals of `reached` (option indices): every one of them but
    /// `running` (which has these steps already) gets the segment, rewarded by
    /// `reward(option, before, after)` and done on the last step. Then the segment starts over.
    pub fn share(
        &mut self,
        reached: &[usize],
        running: usize,
        buffers: &mut [ReplayBuffer],
        reward: impl Fn(usize, &[f64], &[f64]) -> f64,
    ) {
        let others: Vec<usize> = reached.iter().copied().filter(|&o| o != running).collect();
        self.share_with(&others, |o, e| buffers[o].push(e), reward);
    }

    /// Like [`share`](Self::share), handing each option's experiences to `sink` (for learners
    /// that keep their own buffer); `to` lists the options that get the segment.
    pub fn share_with(
        &mut self,
        to: &[usize],
        mut sink: impl FnMut(usize, Experience),
        reward: impl Fn(usize, &[f64], &[f64]) -> f64,
    ) {
        let n = self.steps.len();
        for &o in to {
            for (i, s) in self.steps.iter().enumerate() {
                sink(
                    o,
                    Experience {
                        observation: s.observation.clone(),
                        action: s.action,
                        reward: reward(o, &s.observation, &s.next_observation),
                        next_observation: s.next_observation.clone(),
                        done: i + 1 == n,
                    },
                );
            }
        }
        self.steps.clear();
    }

    /// Forgets the recorded steps (a subgoal of no other option was reached, or a new episode).
    pub fn clear(&mut self) {
        self.steps.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn experience(i: usize) -> Experience {
        Experience {
            observation: vec![i as f64],
            action: i,
            reward: 0.0,
            next_observation: vec![i as f64 + 1.0],
            done: false,
        }
    }

    #[test]
    fn the_ring_buffer_drops_the_oldest() {
        let mut b = ReplayBuffer::new(3);
        for i in 0..5 {
            b.push(experience(i));
        }
        assert_eq!(b.len(), 3);
        assert_eq!(b.get(0).unwrap().action, 2);
        assert_eq!(b.get(2).unwrap().action, 4);
    }

    /// A chain 0 -> 1 -> 2 -> 3 with rewards 1, 2, 4, then a step that does not continue it.
    fn chain() -> ReplayBuffer {
        let mut b = ReplayBuffer::new(10);
        for (i, r) in [1.0, 2.0, 4.0].into_iter().enumerate() {
            b.push(Experience { reward: r, ..experience(i) });
        }
        b.push(Experience { reward: 8.0, ..experience(7) });
        b
    }

    #[test]
    fn multi_step_sums_discounted_rewards_up_to_n_steps() {
        let b = chain();
        let three = b.multi_step(0, 3, 0.5).unwrap();
        assert_eq!(
            (three.reward, three.next_observation, three.discount),
            (1.0 + 0.5 * 2.0 + 0.25 * 4.0, &[3.0][..], 0.125)
        );
        let one = b.multi_step(1, 1, 0.5).unwrap();
        assert_eq!((one.reward, one.next_observation, one.discount), (2.0, &[2.0][..], 0.5));
    }

    #[test]
    fn multi_step_stops_where_the_sequence_breaks_or_the_option_ended() {
        let b = chain();
        // Experience 3 (observation 7) does not continue experience 2 (next observation 3).
        let broken = b.multi_step(1, 5, 0.5).unwrap();
        assert_eq!((broken.reward, broken.next_observation, broken.discount), (2.0 + 0.5 * 4.0, &[3.0][..], 0.25));
        // The buffer's end.
        let end = b.multi_step(3, 5, 0.5).unwrap();
        assert_eq!((end.reward, end.discount), (8.0, 0.5));
        assert!(b.multi_step(4, 2, 0.5).is_none());
        let mut done = chain();
        done.items[1].done = true;
        let ended = done.multi_step(0, 3, 0.5).unwrap();
        assert_eq!((ended.reward, ended.next_observation, ended.discount), (1.0 + 0.5 * 2.0, &[2.0][..], 0.0));
    }

    #[test]
    fn sharing_relabels_the_segment_for_every_other_reached_option() {
        let mut buffers = vec![ReplayBuffer::new(10), ReplayBuffer::new(10), ReplayBuffer::new(10)];
        let mut seg = SharedSegment::default();
        for t in 0..3 {
            seg.record(&[t as f64], t, &[t as f64 + 1.0]);
        }
        // Running option 0; the last step reached the subgoals of options 0 and 2. Option 2's
        // reward: 10 x option + the gain in x.
        seg.share(&[0, 2], 0, &mut buffers, |o, before, after| 10.0 * o as f64 + after[0] - before[0]);
        assert!(buffers[0].is_empty(), "the running option has the steps already");
        assert!(buffers[1].is_empty(), "option 1 was not reached");
        let shared: Vec<(usize, f64, bool)> =
            (0..3).map(|i| buffers[2].get(i).unwrap()).map(|e| (e.action, e.reward, e.done)).collect();
        assert_eq!(shared, [(0, 21.0, false), (1, 21.0, false), (2, 21.0, true)]);
        assert!(seg.is_empty(), "the segment starts over");
    }
}

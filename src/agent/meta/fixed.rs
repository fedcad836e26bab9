//! The fixed meta-controller: the demonstrations' most common option sequence, followed in
//! order ([`DemoSequence`]), each option tried again until it reaches its subgoal; no learning.

use super::{CallOutcome, Choice, Decision, MetaController};
use crate::amdp::{AbstractMdp, AbstractState};
use rand_chacha::ChaCha8Rng;

/// One demonstration option sequence and the place in it: the next option after the last one
/// reached; an option that failed is tried again. After a respawn it picks the sequence up
/// where the demonstration was in the same abstract state ([`Self::resync`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DemoSequence {
    sequence: Vec<usize>,
    /// The abstract state the demonstration was in before each option of `sequence`.
    states: Vec<AbstractState>,
    /// Each option's (factor, subgoal).
    targets: Vec<(usize, usize)>,
    next: usize,
}

impl DemoSequence {
    /// Follows the most common of the demonstrations' option sequences (ties: the first).
    pub fn from_amdp(amdp: &AbstractMdp) -> Self {
        let mut counts: Vec<(&Vec<String>, usize)> = Vec::new();
        for seq in &amdp.demo_options {
            match counts.iter_mut().find(|(s, _)| *s == seq) {
                Some((_, c)) => *c += 1,
                None => counts.push((seq, 1)),
            }
        }
        let best = counts.iter().max_by(|a, b| a.1.cmp(&b.1).then(std::cmp::Ordering::Greater)).map(|(s, _)| *s);
        let sequence: Vec<usize> = best
            .map(|s| s.iter().filter_map(|id| amdp.options.iter().position(|o| &o.id == id)).collect())
            .unwrap_or_default();
        let mut states = Vec::with_capacity(sequence.len());
        let mut state = amdp.start.clone();
        for &o in &sequence {
            states.push(state.clone());
            let option = &amdp.options[o];
            state.0[option.factor] = Some(option.subgoal);
        }
        let targets = sequence.iter().map(|&o| (amdp.options[o].factor, amdp.options[o].subgoal)).collect();
        DemoSequence { sequence, states, targets, next: 0 }
    }

    /// Moves past the options whose subgoals `state` already holds: reaching one subgoal can
    /// reach the next at the same step (the key subgoal is where the key is taken), and an option
    /// whose subgoal holds may not start, so the sequence would otherwise wait on it forever.
    pub fn skip_held(&mut self, state: &AbstractState) {
        while let Some(&(factor, subgoal)) = self.targets.get(self.next) {
            if state.0.get(factor).copied().flatten() != Some(subgoal) {
                break;
            }
            self.next += 1;
        }
    }

    /// Continues from the last point of the sequence where the demonstration was in `state`
    /// (a respawn at the start with the key goes on toward the door, not back to the key); the
    /// sequence's start when it never was.
    pub fn resync(&mut self, state: &AbstractState) {
        self.next = self.states.iter().rposition(|s| s == state).unwrap_or(0);
    }

    /// True once every option of the sequence has reached its subgoal.
    pub fn done(&self) -> bool {
        self.next >= self.sequence.len()
    }

    /// The sequence's last option, which acts on once the sequence is done: the demonstrations
    /// reached their last subgoal a step or so before their episodes ended (the door is touched
    /// one step after the subgoal 5 px short of it), and the sequence has nothing after it.
    pub fn finisher(&self) -> Option<usize> {
        self.sequence.last().copied()
    }

    /// The option to run now (`None` once the sequence is done).
    pub fn current(&self) -> Option<usize> {
        self.sequence.get(self.next).copied()
    }

    /// The current option if it may start (one of `allowed`), else the first allowed one.
    pub fn choose(&self, allowed: &[usize]) -> Option<usize> {
        self.current().filter(|o| allowed.contains(o)).or_else(|| allowed.first().copied())
    }

    /// Records how the current option ended.
    pub fn finished(&mut self, reached: bool) {
        if reached {
            self.next += 1;
        }
    }

    /// Starts the sequence over (a new episode).
    pub fn restart(&mut self) {
        self.next = 0;
    }
}

/// Follows the demonstrations' sequence, one place in it per simulator.
#[derive(Debug, Clone)]
pub struct Fixed {
    sequence: DemoSequence,
    /// Each stream's place in the sequence.
    streams: Vec<DemoSequence>,
}

impl Fixed {
    /// Follows the most common of `amdp`'s demonstration sequences.
    pub fn new(amdp: &AbstractMdp) -> Self {
        Fixed { sequence: DemoSequence::from_amdp(amdp), streams: Vec::new() }
    }
}

impl MetaController for Fixed {
    fn start_episode(&mut self, stream: usize) {
        if self.streams.len() <= stream {
            self.streams.resize(stream + 1, self.sequence.clone());
        }
        self.streams[stream].restart();
    }

    fn choose(&mut self, at: &Decision<'_>, _rng: &mut ChaCha8Rng) -> Option<Choice> {
        let sequence = &mut self.streams[at.stream];
        sequence.skip_held(at.state);
        if sequence.done() {
            // Its last option acts on, not learning, till the episode ends (see Choice).
            return sequence.finisher().map(|option| Choice { option, acting_only: true, teaches: true });
        }
        sequence.choose(at.allowed).map(Choice::call)
    }

    fn call_ended(&mut self, call: &CallOutcome<'_>, _rng: &mut ChaCha8Rng) {
        if !call.choice.acting_only {
            self.streams[call.stream].finished(call.reached);
        }
    }

    fn respawned(&mut self, stream: usize, state: &AbstractState) {
        self.streams[stream].resync(state);
    }

    fn greedy(&self, state: &AbstractState, allowed: &[usize]) -> Option<(usize, Option<f64>)> {
        let mut sequence = self.sequence.clone();
        sequence.resync(state);
        sequence.skip_held(state);
        sequence.current().filter(|o| allowed.contains(o)).map(|o| (o, None))
    }
}

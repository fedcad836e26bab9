//! The paper's meta-controller: tabular Q-learning over (abstract state, option) with the SMDP
//! update over the option's duration, epsilon-greedy among the options that may start (epsilon
//! 0.1, learning rate 0.2, gamma 0.99). [`MetaParams`] are its hyperparameters, [`QTable`] the
//! table and its update, [`QLearning`] the [`MetaController`]; meta.json is the table.

use std::borrow::Cow;
use std::collections::HashMap;
use std::path::Path;

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::{CallOutcome, Choice, Decision, DemoChoices, MetaController, Phase};
use crate::amdp::{AbstractMdp, AbstractState};
use crate::error::Result;

/// Hyperparameters of the tabular meta-controller (the paper's defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MetaParams {
    /// Probability of a random option.
    pub epsilon: f64,
    /// Q-learning step size.
    pub learning_rate: f64,
    /// Discount per primitive step.
    pub gamma: f64,
    /// Beyond the paper: learn only from option calls that start where the abstract state is
    /// exact, at the episode's start or at the subgoal the previous call reached. After a call
    /// that timed out, fell or lost a life the state still names the last subgoal, but the agent
    /// is elsewhere, and what the next call finds there is credited to that subgoal (ant maze,
    /// Q-learning seed 1: every goal its top-right option reached from the top-left corner came
    /// right after the goal's option timed out near the goal, and the greedy table went back).
    pub learn_only_at_subgoals: bool,
    /// Beyond the paper: a call that loses a life ends the table's episode, so its value is
    /// what it earned and not what the respawn can still earn; without it a call that dies
    /// bootstraps from the respawn's state and dying costs the table only time. Baselines' Atari
    /// DQN learns with a lost life as terminal (EpisodicLifeEnv), as the option learners here do.
    pub lost_life_terminal: bool,
    /// Beyond the paper: the value of a pair (abstract state, option) the table has not learned
    /// from yet (the paper: 0). Set to the task's return (the room: 400), every option is tried
    /// from every state it may start in until its value falls to what the calls earn, where
    /// with 0 a pair that once earned a trace of reward outranks every untried one and the
    /// greedy choice stops exploring (with `lost_life_terminal`, configs/room.toml, 2 of 5
    /// seeds never took the key). Training chooses by these values; eval and the route by a
    /// second table learned from the same calls from 0 ([`QTable::learned_value`]), since a
    /// pair tried a few times keeps most of its initial value (400 x 0.8^n after n failures).
    pub initial_value: f64,
    /// Beyond the paper: an option may start in an abstract state only if a demonstration
    /// started it there (where the demos never were, or started none of the options allowed
    /// there, every allowed option may, as the paper's initiation sets have it). The paper lets
    /// every option start wherever its subgoal does not hold, and the table tries shortcuts the
    /// demos never took (the room: from the key straight to the rope, from the ladder's foot
    /// straight to a door); one that once succeeds outranks the demos' route on a few lucky
    /// calls, the route's options get fewer calls, and eval follows the shortcut into a wall.
    /// The table still learns where the demos branch (which door) and how much each is worth.
    pub demo_initiation: bool,
}

impl MetaParams {
    /// Checks the parameters: `Err((key, what is wrong))` names the first bad one.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        for (key, value) in [("epsilon", self.epsilon), ("learning_rate", self.learning_rate), ("gamma", self.gamma)] {
            if !(0.0..=1.0).contains(&value) {
                return Err((key, "must lie in [0, 1]".to_owned()));
            }
        }
        if !self.initial_value.is_finite() {
            return Err(("initial_value", "must be a finite number".to_owned()));
        }
        Ok(())
    }
}

impl Default for MetaParams {
    fn default() -> Self {
        MetaParams {
            epsilon: 0.1,
            learning_rate: 0.2,
            gamma: 0.99,
            learn_only_at_subgoals: false,
            lost_life_terminal: false,
            initial_value: 0.0,
            demo_initiation: false,
        }
    }
}

/// Q-values of (abstract state, option): the ones training chooses by, from the table's initial
/// value ([`MetaParams::initial_value`]; 0 unless asked), and the learned ones eval chooses by,
/// from 0, both updated from every call (the same numbers when the initial value is 0).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct QTable {
    n_options: usize,
    initial_value: f64,
    values: HashMap<AbstractState, StateValues>,
}

/// One abstract state's row of the table.
#[derive(Debug, Clone, PartialEq)]
struct StateValues {
    /// Q(state, option), per option, from the initial value: what training chooses by.
    values: Vec<f64>,
    /// Q(state, option), per option, from 0: what eval chooses by.
    learned: Vec<f64>,
    /// How many option calls each value learned from: a value taught by a few calls is a guess.
    updates: Vec<u64>,
}

/// One finished option, as the meta-controller learns from it.
#[derive(Debug, Clone, PartialEq)]
pub struct OptionOutcome<'a> {
    /// Where the option started.
    pub state: &'a AbstractState,
    /// It started where `state` is exact: the episode's start or the subgoal the previous call
    /// reached (see [`MetaParams::learn_only_at_subgoals`]).
    pub started_at_subgoal: bool,
    /// The option (index into the abstract MDP's options).
    pub option: usize,
    /// Extrinsic reward discounted within the option: sum over its steps of gamma^i r_i.
    pub discounted_reward: f64,
    /// Primitive steps the option ran.
    pub duration: u32,
    /// Where it ended.
    pub next_state: &'a AbstractState,
    /// Nothing follows it to bootstrap from: the episode terminated (not a step limit's
    /// truncation), or it lost a life with [`MetaParams::lost_life_terminal`].
    pub terminal: bool,
    /// Options that may start in `next_state`.
    pub next_allowed: &'a [usize],
}

impl QTable {
    /// An empty table over `n_options` options, every pair worth 0 until learned from.
    pub fn new(n_options: usize) -> Self {
        Self::with_initial_value(n_options, 0.0)
    }

    /// An empty table over `n_options` options, every pair worth `initial_value` until learned from.
    pub fn with_initial_value(n_options: usize, initial_value: f64) -> Self {
        QTable { n_options, initial_value, values: HashMap::new() }
    }

    /// Q(state, option) as training sees it (an untried pair: the initial value).
    pub fn value(&self, state: &AbstractState, option: usize) -> f64 {
        self.values.get(state).map_or(self.initial_value, |row| row.values[option])
    }

    /// Q(state, option) as eval sees it: learned from the same calls from 0, bootstrapping from
    /// its own values (an initial value is there to make training try a pair, not a
    /// measurement); [`value`](Self::value) itself when the initial value is 0.
    pub fn learned_value(&self, state: &AbstractState, option: usize) -> f64 {
        self.values.get(state).map_or(0.0, |row| row.learned[option])
    }

    /// The SMDP Q-learning update: Q(s, o) += lr (R + gamma^k max_o' Q(s', o') - Q(s, o)), with
    /// the bootstrap left out at the end of an episode. Returns the TD error (0 for a call
    /// `learn_only_at_subgoals` leaves out, which changes nothing).
    pub fn update(&mut self, params: &MetaParams, outcome: &OptionOutcome<'_>) -> f64 {
        if params.learn_only_at_subgoals && !outcome.started_at_subgoal {
            return 0.0;
        }
        let bootstrap = |value: &dyn Fn(usize) -> f64| {
            if outcome.terminal || outcome.next_allowed.is_empty() {
                return 0.0;
            }
            let best = outcome.next_allowed.iter().map(|&o| value(o)).fold(f64::NEG_INFINITY, f64::max);
            params.gamma.powi(outcome.duration as i32) * best
        };
        let next = outcome.next_state;
        let (chosen, learned) = (bootstrap(&|o| self.value(next, o)), bootstrap(&|o| self.learned_value(next, o)));
        let (n, initial) = (self.n_options, self.initial_value);
        let row = self.values.entry(outcome.state.clone()).or_insert_with(|| StateValues {
            values: vec![initial; n],
            learned: vec![0.0; n],
            updates: vec![0; n],
        });
        let o = outcome.option;
        let td = outcome.discounted_reward + chosen - row.values[o];
        row.values[o] += params.learning_rate * td;
        row.learned[o] += params.learning_rate * (outcome.discounted_reward + learned - row.learned[o]);
        row.updates[o] += 1;
        td
    }

    /// The best option among `allowed` by the values training chooses with, ties broken
    /// uniformly at random (`None` if none is allowed). Why not the lowest index: before the
    /// first reward every value is 0, and a fixed tie-break makes the greedy 90% of choices
    /// repeat one option per state, so the table only explores through epsilon
    /// (configs/room.toml, seed 5, 2M steps: 34k of 72k option calls went to one option, 28k to
    /// another, every other about 700; no key in three of five seeds).
    pub fn greedy_random_ties(&self, state: &AbstractState, allowed: &[usize], rng: &mut impl Rng) -> Option<usize> {
        best_random_ties(allowed, |o| self.value(state, o), rng)
    }

    /// Epsilon-greedy among `allowed` (greedy ties broken at random), by the values training
    /// chooses with.
    pub fn choose(
        &self,
        params: &MetaParams,
        state: &AbstractState,
        allowed: &[usize],
        rng: &mut impl Rng,
    ) -> Option<usize> {
        epsilon_greedy(params.epsilon, allowed, |o| self.value(state, o), rng)
    }

    /// Epsilon-greedy among `allowed` by the learned values ([`learned_value`](Self::learned_value)):
    /// eval's choice (`epsilon` 0: greedy).
    pub fn choose_learned(
        &self,
        epsilon: f64,
        state: &AbstractState,
        allowed: &[usize],
        rng: &mut impl Rng,
    ) -> Option<usize> {
        if epsilon > 0.0 {
            epsilon_greedy(epsilon, allowed, |o| self.learned_value(state, o), rng)
        } else {
            best_random_ties(allowed, |o| self.learned_value(state, o), rng)
        }
    }

    /// Number of abstract states with a learned value.
    pub fn n_visited(&self) -> usize {
        self.values.len()
    }

    /// The table as a list sorted by state (JSON objects need string keys; meta.json is this).
    pub fn to_entries(&self) -> Vec<QEntry> {
        let mut entries: Vec<QEntry> = self
            .values
            .iter()
            .map(|(s, row)| QEntry {
                state: s.clone(),
                values: row.values.clone(),
                updates: row.updates.clone(),
                // Kept only where it differs from the values (an initial value other than 0).
                learned: if self.initial_value == 0.0 { Vec::new() } else { row.learned.clone() },
            })
            .collect();
        entries.sort_by(|a, b| a.state.0.cmp(&b.state.0));
        entries
    }

    /// The table back from [`to_entries`](Self::to_entries), of a table whose untried pairs
    /// are worth `initial_value`. Entries without update counts (meta.json before they were
    /// kept) count none; without learned values (an initial value of 0) they are the values.
    pub fn from_entries(n_options: usize, initial_value: f64, entries: Vec<QEntry>) -> Self {
        let rows = entries.into_iter().map(|e| {
            let updates = if e.updates.len() == e.values.len() { e.updates } else { vec![0; e.values.len()] };
            let learned = if e.learned.len() == e.values.len() { e.learned } else { e.values.clone() };
            (e.state, StateValues { values: e.values, learned, updates })
        });
        QTable { n_options, initial_value, values: rows.collect() }
    }

    /// How many option calls Q(state, option) learned from.
    pub fn updates(&self, state: &AbstractState, option: usize) -> u64 {
        self.values.get(state).map_or(0, |row| row.updates[option])
    }
}

/// The option among `allowed` of the highest `value`, ties broken uniformly at random.
fn best_random_ties(allowed: &[usize], value: impl Fn(usize) -> f64, rng: &mut impl Rng) -> Option<usize> {
    let best = allowed.iter().map(|&o| value(o)).fold(f64::NEG_INFINITY, f64::max);
    let ties: Vec<usize> = allowed.iter().copied().filter(|&o| value(o) == best).collect();
    match ties.len() {
        0 => None,
        1 => Some(ties[0]),
        n => Some(ties[rng.gen_range(0..n)]),
    }
}

/// A random option among `allowed` with probability `epsilon`, else the best by `value`.
fn epsilon_greedy(epsilon: f64, allowed: &[usize], value: impl Fn(usize) -> f64, rng: &mut impl Rng) -> Option<usize> {
    if allowed.is_empty() {
        return None;
    }
    if rng.gen::<f64>() < epsilon {
        return Some(allowed[rng.gen_range(0..allowed.len())]);
    }
    best_random_ties(allowed, value, rng)
}

/// One abstract state's Q-values, as meta.json stores them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QEntry {
    /// The abstract state.
    pub state: AbstractState,
    /// One value per option.
    pub values: Vec<f64>,
    /// Per option, how many option calls its value learned from.
    #[serde(default)]
    pub updates: Vec<u64>,
    /// Per option, the value learned from 0 that eval chooses by, where the table has an
    /// initial value other than 0 (else the values are that, and this is empty).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub learned: Vec<f64>,
}

/// The file of the table, in a run's folder (and its checkpoint's).
const TABLE_FILE: &str = "meta.json";

/// Whether a call is terminal for the table (no bootstrap): when the episode terminated, and,
/// with `lost_life_terminal`, when it lost a life.
fn terminal(terminated: bool, lost_life: bool, params: &MetaParams) -> bool {
    terminated || (lost_life && params.lost_life_terminal)
}

/// The paper's meta-controller: [`QTable`] learned with [`MetaParams`].
#[derive(Debug, Clone)]
pub struct QLearning {
    params: MetaParams,
    table: QTable,
    /// Where the demonstrations started which options (empty without an abstract MDP's demos):
    /// the initiation sets with [`MetaParams::demo_initiation`], and what policy reuse copies.
    demos: DemoChoices,
}

impl QLearning {
    /// An empty table over `n_options` options, any of them allowed wherever the abstract MDP
    /// allows it (no demonstrations to take [`MetaParams::demo_initiation`] from).
    pub fn new(params: MetaParams, n_options: usize) -> Self {
        QLearning {
            table: QTable::with_initial_value(n_options, params.initial_value),
            params,
            demos: DemoChoices::default(),
        }
    }

    /// An empty table over `amdp`'s options, with its demonstrations' choices (the initiation
    /// sets where [`MetaParams::demo_initiation`] asks for them).
    pub fn for_amdp(params: MetaParams, amdp: &AbstractMdp) -> Self {
        QLearning { demos: DemoChoices::from_amdp(amdp), ..Self::new(params, amdp.options.len()) }
    }

    /// What the demonstrations chose in each abstract state.
    pub(super) fn demos(&self) -> &DemoChoices {
        &self.demos
    }

    /// The options among `allowed` that may start in `state`: those the demonstrations started
    /// there with [`MetaParams::demo_initiation`] (all of `allowed` where they started none).
    fn may_start<'a>(&self, state: &AbstractState, allowed: &'a [usize]) -> Cow<'a, [usize]> {
        let demos = if self.params.demo_initiation { self.demos.started(state, allowed) } else { Vec::new() };
        if demos.is_empty() {
            Cow::Borrowed(allowed)
        } else {
            Cow::Owned(demos)
        }
    }

    /// Its choice as training or eval makes it (policy reuse explores through it too).
    pub(super) fn choose_option(&self, at: &Decision<'_>, rng: &mut ChaCha8Rng) -> Option<usize> {
        let allowed = self.may_start(at.state, at.allowed);
        match at.phase {
            Phase::Train => self.table.choose(&self.params, at.state, &allowed, rng),
            // Eval: the learned values, with --meta-epsilon's exploration where asked.
            Phase::Eval { epsilon } => self.table.choose_learned(epsilon, at.state, &allowed, rng),
        }
    }

    fn read(&mut self, path: &Path) -> Result<()> {
        let entries: Vec<QEntry> = crate::io::read_json(path)?;
        self.table = QTable::from_entries(self.table.n_options, self.table.initial_value, entries);
        Ok(())
    }
}

impl MetaController for QLearning {
    fn choose(&mut self, at: &Decision<'_>, rng: &mut ChaCha8Rng) -> Option<Choice> {
        self.choose_option(at, rng).map(Choice::call)
    }

    fn call_ended(&mut self, call: &CallOutcome<'_>, _rng: &mut ChaCha8Rng) {
        if !call.learn {
            return;
        }
        let allowed = call.amdp.allowed(call.next_state);
        let next_allowed = self.may_start(call.next_state, &allowed);
        self.table.update(
            &self.params,
            &OptionOutcome {
                state: call.start,
                started_at_subgoal: call.started_at_subgoal,
                option: call.choice.option,
                discounted_reward: call.discounted_reward,
                duration: call.duration,
                next_state: call.next_state,
                terminal: terminal(call.terminated, call.lost_life, &self.params),
                next_allowed: &next_allowed,
            },
        );
    }

    fn greedy(&self, state: &AbstractState, allowed: &[usize]) -> Option<(usize, Option<f64>)> {
        let value = |o: usize| self.table.learned_value(state, o);
        let best = self.may_start(state, allowed).iter().copied().fold(None, |best: Option<usize>, o| match best {
            Some(b) if value(b) >= value(o) => Some(b),
            _ => Some(o),
        })?;
        Some((best, Some(value(best))))
    }

    fn checkpoint(&self, dir: &Path) -> Result<()> {
        crate::io::write_json(&dir.join(TABLE_FILE), &self.table.to_entries())
    }

    fn restore(&mut self, dir: &Path) -> Result<()> {
        self.read(&dir.join(TABLE_FILE))
    }

    fn save(&self, run_dir: &Path) -> Result<()> {
        self.checkpoint(run_dir)
    }

    fn load(&mut self, run_dir: &Path) -> Result<()> {
        self.read(&run_dir.join(TABLE_FILE))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn state(v: &[Option<usize>]) -> AbstractState {
        AbstractState(v.to_vec())
    }

    /// An option outcome: (state, option, discounted reward, duration, next state, terminal, next allowed).
    fn outcome<'a>(
        state: &'a AbstractState,
        option: usize,
        discounted_reward: f64,
        duration: u32,
        next_state: &'a AbstractState,
        terminal: bool,
        next_allowed: &'a [usize],
    ) -> OptionOutcome<'a> {
        OptionOutcome {
            state,
            started_at_subgoal: true,
            option,
            discounted_reward,
            duration,
            next_state,
            terminal,
            next_allowed,
        }
    }

    #[test]
    fn smdp_update_discounts_over_the_options_duration() {
        let params = MetaParams::default();
        let mut q = QTable::new(3);
        let (s, s2) = (state(&[None]), state(&[Some(0)]));
        // Seed Q(s2, 1) = 10 and Q(s2, 2) = 20 by direct terminal updates: 0.2 * 50 = 10, 0.2 * 100 = 20.
        for (o, r) in [(1, 50.0), (2, 100.0)] {
            q.update(&params, &outcome(&s2, o, r, 1, &s2, true, &[]));
        }
        assert_eq!((q.value(&s2, 1), q.value(&s2, 2)), (10.0, 20.0));
        // From s, option 0 ran 10 steps collecting a discounted 5; only option 1 may start in s2.
        let td = q.update(&params, &outcome(&s, 0, 5.0, 10, &s2, false, &[1]));
        let expected_target = 5.0 + 0.99f64.powi(10) * 10.0;
        assert!((td - expected_target).abs() < 1e-12);
        assert!((q.value(&s, 0) - 0.2 * expected_target).abs() < 1e-12);
        // With option 2 allowed too, the bootstrap takes the larger value.
        let before = q.value(&s, 0);
        q.update(&params, &outcome(&s, 0, 5.0, 10, &s2, false, &[1, 2]));
        let target = 5.0 + 0.99f64.powi(10) * 20.0;
        assert!((q.value(&s, 0) - (before + 0.2 * (target - before))).abs() < 1e-12);
    }

    /// A call that started off its state's subgoal (after a timeout) teaches the table only
    /// when `learn_only_at_subgoals` is off (the paper's setting).
    #[test]
    fn learn_only_at_subgoals_leaves_out_calls_that_started_elsewhere() {
        let (s, s2) = (state(&[Some(1)]), state(&[None]));
        let after_a_timeout = OptionOutcome { started_at_subgoal: false, ..outcome(&s, 0, 0.7, 32, &s2, true, &[]) };
        for (only_at_subgoals, expected) in [(false, 0.2 * 0.7), (true, 0.0)] {
            let params = MetaParams { learn_only_at_subgoals: only_at_subgoals, ..MetaParams::default() };
            let mut q = QTable::new(3);
            q.update(&params, &after_a_timeout);
            assert!((q.value(&s, 0) - expected).abs() < 1e-12, "{only_at_subgoals}: {}", q.value(&s, 0));
            assert_eq!(q.updates(&s, 0), u64::from(!only_at_subgoals));
            // A call from the subgoal itself is learned from either way.
            q.update(&params, &outcome(&s, 1, 0.5, 10, &s2, true, &[]));
            assert!((q.value(&s, 1) - 0.1).abs() < 1e-12);
        }
    }

    #[test]
    fn greedy_and_epsilon_choices() {
        let params = MetaParams { epsilon: 0.0, ..MetaParams::default() };
        let mut q = QTable::new(3);
        let s = state(&[None]);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        assert!(matches!(q.greedy_random_ties(&s, &[2, 1], &mut rng), Some(1 | 2)), "all zero: one of the allowed");
        q.update(&params, &outcome(&s, 1, 1.0, 1, &s, true, &[]));
        assert_eq!(q.choose(&params, &s, &[0, 1, 2], &mut rng), Some(1));
        assert!(matches!(q.choose(&params, &s, &[0, 2], &mut rng), Some(0 | 2)), "only allowed options");
        assert_eq!(q.choose(&params, &s, &[], &mut rng), None);
        // epsilon 1: uniform among the allowed.
        let all_random = MetaParams { epsilon: 1.0, ..MetaParams::default() };
        let picks: std::collections::BTreeSet<_> =
            (0..200).map(|_| q.choose(&all_random, &s, &[0, 2], &mut rng).unwrap()).collect();
        assert_eq!(picks.into_iter().collect::<Vec<_>>(), [0, 2]);
    }

    /// Regression (issue 13): the greedy choice among equal values was always the lowest index.
    #[test]
    fn greedy_ties_are_broken_uniformly_at_random_and_a_larger_value_always_wins() {
        let params = MetaParams { epsilon: 0.0, ..MetaParams::default() };
        let mut q = QTable::new(4);
        let s = state(&[None]);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut counts = [0usize; 4];
        for _ in 0..3000 {
            counts[q.choose(&params, &s, &[1, 2, 3], &mut rng).unwrap()] += 1;
        }
        assert_eq!(counts[0], 0, "only allowed options");
        for c in &counts[1..] {
            assert!((900..=1100).contains(c), "uniform over the three tied options: {counts:?}");
        }
        // The same seed gives the same choices.
        let picks = |seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            (0..20).map(|_| q.choose(&params, &s, &[1, 2, 3], &mut rng).unwrap()).collect::<Vec<_>>()
        };
        assert_eq!(picks(9), picks(9));
        // Q(s, 2) = 0.2 after one update of reward 1: then 2, always.
        q.update(&params, &outcome(&s, 2, 1.0, 1, &s, true, &[]));
        assert_eq!(q.value(&s, 2), 0.2);
        assert!((0..200).all(|_| q.choose(&params, &s, &[1, 2, 3], &mut rng) == Some(2)));
        // Two options tied at the top, one below: the two, half each.
        q.update(&params, &outcome(&s, 3, 1.0, 1, &s, true, &[]));
        let threes = (0..2000).filter(|_| q.choose(&params, &s, &[1, 2, 3], &mut rng) == Some(3)).count();
        assert!((900..=1100).contains(&threes), "{threes}");
        assert_eq!(q.greedy_random_ties(&s, &[], &mut rng), None);
    }

    /// Regression (issue 30): the table bootstrapped after a truncated episode as after a real
    /// end, and took a lost life as nothing lost.
    #[test]
    fn the_table_bootstraps_after_a_truncation_and_not_after_a_lost_life_when_asked() {
        let paper = MetaParams::default();
        let lives = MetaParams { lost_life_terminal: true, ..MetaParams::default() };
        // A truncated episode (the maze's step cap during a call): not terminal.
        assert!(!terminal(false, false, &paper));
        assert!(!terminal(false, false, &lives));
        // A real end: the goal reached, the ant fallen, the last life lost.
        assert!(terminal(true, false, &paper));
        assert!(terminal(true, true, &paper));
        // A life lost with lives left: the paper's setting bootstraps from the respawn.
        assert!(!terminal(false, true, &paper));
        assert!(terminal(false, true, &lives));
    }

    /// An initial value makes training try what it has not (a tried option below it loses to an
    /// untried one, and the first update moves from it), while eval and the route choose by the
    /// values learned from 0 from the same calls.
    #[test]
    fn an_initial_value_sends_training_to_untried_options_and_eval_to_learned_ones() {
        let params = MetaParams { epsilon: 0.0, initial_value: 400.0, ..MetaParams::default() };
        let mut q = QLearning::new(params.clone(), 3);
        let s = state(&[None]);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        assert_eq!(q.table.value(&s, 0), 400.0);
        assert_eq!(q.table.learned_value(&s, 0), 0.0);
        // Option 1 earns 100 (terminal): 400 + 0.2 (100 - 400) = 340 to choose by, 20 learned.
        q.table.update(&params, &outcome(&s, 1, 100.0, 1, &s, true, &[]));
        assert!((q.table.value(&s, 1) - 340.0).abs() < 1e-9);
        assert!((q.table.learned_value(&s, 1) - 20.0).abs() < 1e-9);
        // A bootstrap from an untried state: its initial value to choose by, 0 learned.
        let s2 = state(&[Some(0)]);
        q.table.update(&params, &outcome(&s, 2, 0.0, 1, &s2, false, &[0]));
        assert!((q.table.value(&s, 2) - (400.0 + 0.2 * (0.99 * 400.0 - 400.0))).abs() < 1e-9);
        assert_eq!(q.table.learned_value(&s, 2), 0.0);
        // Training: option 0, untried, outranks both; eval: option 1, the only one that earned.
        assert!((0..50).all(|_| q.table.choose(&params, &s, &[0, 1, 2], &mut rng) == Some(0)));
        let eval = Decision {
            stream: 0,
            state: &s,
            observation: &[],
            allowed: &[0, 1, 2],
            previous: None,
            step: 0,
            phase: Phase::Eval { epsilon: 0.0 },
        };
        assert!((0..50).all(|_| q.choose_option(&eval, &mut rng) == Some(1)));
        assert_eq!(q.greedy(&s, &[0, 1, 2]), Some((1, Some(20.0))));
        // A restored table keeps both, and its initial value for the pairs still untried.
        let dir = tempfile::tempdir().unwrap();
        q.checkpoint(dir.path()).unwrap();
        let mut back = QLearning::new(params, 3);
        back.restore(dir.path()).unwrap();
        assert_eq!(back.table, q.table);
        assert_eq!(back.table.value(&state(&[Some(1)]), 0), 400.0);
        // Without an initial value the two are one: meta.json keeps no learned values.
        let mut paper = QTable::new(3);
        paper.update(&MetaParams::default(), &outcome(&s, 1, 100.0, 1, &s, true, &[]));
        assert_eq!((paper.value(&s, 1), paper.learned_value(&s, 1)), (20.0, 20.0));
        assert!(paper.to_entries().iter().all(|e| e.learned.is_empty()));
        assert_eq!(QTable::from_entries(3, 0.0, paper.to_entries()), paper);
    }

    #[test]
    fn an_initial_value_must_be_finite() {
        let bad = MetaParams { initial_value: f64::NAN, ..MetaParams::default() };
        assert_eq!(bad.check().unwrap_err().0, "initial_value");
    }
}

//! The one episode runner of training and eval: Algorithm 1's call-and-return (or the flat
//! agent's episode) on `num_envs` simulators stepped in lock step.
//!
//! Each simulator runs its own episode. One round ([`Runner::advance`]) is: in simulator order,
//! every simulator whose option has ended gets a new one from the meta-controller and every
//! option picks its action; then all simulators step at once (rayon: the physics is the cost);
//! then, in simulator order again, every call takes its step ([`call_step`]: the learner
//! records it, options end, the meta-controller learns) and finished episodes are handed back. Every random choice is made in the ordered
//! phases from one RNG, so the same seed and `num_envs` give the same run, and one simulator
//! gives exactly the sequential loop of the paper.
//!
//! Per option call: the option acts until its subgoal is reached, it times out
//! (`option_timeout` steps), a life is lost ([`super::life`]), or the episode ends; it learns
//! from its intrinsic reward; when the agent reaches another option's subgoal, the steps since
//! the last subgoal go to that option too if it takes shared experience (DQN); the
//! meta-controller learns from the discounted extrinsic reward over the call (SMDP
//! Q-learning). The flat agent runs the same loop with one call that lasts the episode. Eval
//! runs the same code without learning: greedy meta-controller, each option with its
//! evaluation action.

use std::collections::BTreeSet;

use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::best::BestNetworks;
use super::life::LifeWatch;
use super::records::{EpisodeRecord, OptionEnd, OptionRecord};
use super::shaping;
use super::{flat_learner_reward, TrainConfig};
use crate::agent::learner::{EvalPolicy, OptionLearner, StepEnd, Transition};
use crate::agent::meta::{CallOutcome, Choice, Decision, MetaController, Phase};
use crate::agent::replay::{Experience, SharedSegment};
use crate::agent::tensors::TensorFile;
use crate::amdp::{AbstractMdp, AbstractState};
use crate::env::{Action, Env, InvalidAction, Step};
use crate::error::{Error, Result};

/// The abstract MDP, the meta-controller over it, and each option's best network.
pub(super) struct Hierarchy {
    pub amdp: AbstractMdp,
    pub meta: Box<dyn MetaController>,
    pub best: BestNetworks,
    /// Each option's best network so far ([`super::best`]), once it has one.
    pub kept: Vec<Option<TensorFile>>,
}

impl Hierarchy {
    pub fn new(meta: Box<dyn MetaController>, amdp: AbstractMdp) -> Self {
        let n = amdp.options.len();
        Hierarchy { meta, best: BestNetworks::new(n), kept: (0..n).map(|_| None).collect(), amdp }
    }
}

/// Whether the runner learns (training) or only plays (eval, each learner as its policy says).
pub(super) enum Mode<'a> {
    Train,
    /// `trace`: keep every step of each episode ([`Finished::trace`]); `meta_epsilon`:
    /// how often a learning meta-controller (Q-learning, policy reuse, h-DQN) picks a random
    /// allowed option instead of its greedy one ([`Phase::Eval`]).
    Eval {
        policies: &'a [EvalPolicy],
        trace: bool,
        meta_epsilon: f64,
    },
}

impl Mode<'_> {
    /// The meta-controller's phase.
    fn phase(&self) -> Phase {
        match self {
            Mode::Train => Phase::Train,
            Mode::Eval { meta_epsilon, .. } => Phase::Eval { epsilon: *meta_epsilon },
        }
    }
}

/// What the runner acts with: the config, the hierarchy with its meta-controller (`None`: the
/// flat agent) and the learners (one per option, or the flat one).
pub(super) struct Agent<'a> {
    pub config: &'a TrainConfig,
    pub hierarchy: Option<&'a mut Hierarchy>,
    pub learners: &'a mut [Box<dyn OptionLearner>],
    pub mode: Mode<'a>,
}

/// The counters and records a run carries between rounds (checkpointed with the run).
pub(super) struct Tally<'a> {
    /// Primitive steps so far.
    pub step: &'a mut u64,
    /// Steps the run may take (`u64::MAX` in eval).
    pub budget: u64,
    pub rng: &'a mut ChaCha8Rng,
    pub option_calls: &'a mut Vec<OptionRecord>,
}

/// An episode that ended: its row of metrics.csv and, for eval, the subgoals it reached.
pub(super) struct Finished {
    pub record: EpisodeRecord,
    pub reached: BTreeSet<usize>,
    /// Eval with `trace`: one row per step, as `hsg replay` writes them: the observation before
    /// the action, the action (one value, or one per dimension), the reward, and the option
    /// that took it (its index in the abstract MDP; -1 for a flat agent).
    pub trace: Vec<Vec<f64>>,
}

/// The option running in one simulator.
struct Call {
    /// The meta-controller's choice: the option, and whether it acts only
    /// ([`Choice::acting_only`]).
    choice: Choice,
    /// The abstract state and the observation the meta-controller chose at.
    start: AbstractState,
    start_observation: Vec<f64>,
    /// Extrinsic reward over the call, discounted per step (SMDP) and summed (h-DQN).
    discounted: f64,
    extrinsic: f64,
    /// Steps so far.
    k: u32,
}

impl Call {
    fn new(choice: Choice, start: &AbstractState, observation: &[f64]) -> Self {
        Call {
            choice,
            start: start.clone(),
            start_observation: observation.to_vec(),
            discounted: 0.0,
            extrinsic: 0.0,
            k: 0,
        }
    }
}

/// One simulator's episode in progress.
struct Episode {
    number: u64,
    life: LifeWatch,
    state: AbstractState,
    /// The agent is where `state` says: at the start, or the last call reached its subgoal
    /// (`meta_params.learn_only_at_subgoals`).
    at_subgoal: bool,
    segment: SharedSegment,
    ret: f64,
    length: u64,
    success: bool,
    options_run: u64,
    reached_count: u64,
    reached: BTreeSet<usize>,
    call: Option<Call>,
    /// The option the last call ran ([`Decision::previous`]).
    last_option: Option<usize>,
    trace: Vec<Vec<f64>>,
}

/// A simulator and what it is doing.
struct Slot {
    env: Box<dyn Env + Send>,
    episode: Option<Episode>,
    /// This round's observation and action, then the step's outcome.
    observation: Vec<f64>,
    action: Option<Action>,
    outcome: Option<std::result::Result<Step, InvalidAction>>,
}

/// `num_envs` simulators and their episodes.
pub(super) struct Runner {
    slots: Vec<Slot>,
}

impl Runner {
    /// The simulators `envs` (at least one), all idle.
    pub fn new(envs: Vec<Box<dyn Env + Send>>) -> Self {
        let slots = envs
            .into_iter()
            .map(|env| Slot { env, episode: None, observation: Vec::new(), action: None, outcome: None })
            .collect();
        Runner { slots }
    }

    /// The first simulator (for what depends on the simulator's spaces alone).
    pub fn first_env(&self) -> &dyn Env {
        &*self.slots[0].env
    }

    /// True when no simulator is in an episode.
    pub fn idle(&self) -> bool {
        self.slots.iter().all(|s| s.episode.is_none())
    }

    /// Starts an episode (simulator reset with `seed`) in each idle simulator, in order, while
    /// `next` hands out episode numbers.
    pub fn start_episodes(&mut self, agent: &mut Agent<'_>, seed: u64, mut next: impl FnMut() -> Option<u64>) {
        for (stream, slot) in self.slots.iter_mut().enumerate().filter(|(_, s)| s.episode.is_none()) {
            let Some(number) = next() else { return };
            slot.env.reset(seed.wrapping_add(number));
            let observation = slot.env.observation();
            let state = match agent.hierarchy.as_deref_mut() {
                Some(h) => {
                    h.meta.start_episode(stream);
                    h.amdp.next_state(&h.amdp.start, observation)
                }
                None => AbstractState(Vec::new()),
            };
            slot.episode = Some(Episode {
                number,
                life: LifeWatch::new(&*slot.env, observation),
                state,
                at_subgoal: true,
                segment: SharedSegment::default(),
                ret: 0.0,
                length: 0,
                success: false,
                options_run: 0,
                reached_count: 0,
                reached: BTreeSet::new(),
                call: None,
                last_option: None,
                trace: Vec::new(),
            });
        }
    }

    /// One round: every simulator in an episode takes one step. Returns the episodes that
    /// ended, in simulator order.
    pub fn advance(&mut self, agent: &mut Agent<'_>, tally: &mut Tally<'_>) -> Result<Vec<Finished>> {
        let mut finished = Vec::new();
        // Options start and actions are chosen, in simulator order.
        for (i, slot) in self.slots.iter_mut().enumerate() {
            slot.action = None;
            let Some(episode) = &mut slot.episode else { continue };
            if episode.call.is_none() || *tally.step >= tally.budget {
                let observation = slot.env.observation();
                if let Some(call) = episode.call.take() {
                    // The budget ran out while another simulator stepped.
                    let end = CallEnd { end: OptionEnd::Budget, over: false, terminated: false };
                    end_call(agent, tally, i, episode, call, end, observation);
                }
                let started = *tally.step < tally.budget && start_call(agent, tally, i, episode, observation);
                if !started {
                    finished.push(finish(slot.episode.take().expect("in an episode"), *tally.step));
                    continue;
                }
            }
            let o = episode.call.as_ref().map_or(0, |c| c.choice.option);
            slot.observation.clear();
            slot.observation.extend_from_slice(slot.env.observation());
            slot.action = Some(match agent.mode {
                Mode::Train => agent.learners[o].act(i, &slot.observation, tally.rng),
                Mode::Eval { policies, .. } => agent.learners[o].act_eval(&slot.observation, policies[o], tally.rng),
            });
        }
        // All simulators step at once.
        let step = |slot: &mut Slot| {
            if let Some(action) = &slot.action {
                slot.outcome = Some(slot.env.step(action));
            }
        };
        if self.slots.len() == 1 {
            step(&mut self.slots[0]);
        } else {
            self.slots.par_iter_mut().for_each(step);
        }
        // Learners record, options end, episodes finish, in simulator order.
        for (i, slot) in self.slots.iter_mut().enumerate() {
            let (Some(action), Some(outcome)) = (slot.action.take(), slot.outcome.take()) else { continue };
            let s = outcome.map_err(|e| Error::Failed(e.to_string()))?;
            let episode = slot.episode.as_mut().expect("stepped in an episode");
            if let Mode::Eval { trace: true, .. } = agent.mode {
                // The flat agent's one call is no option of an abstract MDP: -1.
                let option = match (&agent.hierarchy, &episode.call) {
                    (Some(_), Some(c)) => c.choice.option as f64,
                    _ => -1.0,
                };
                episode.trace.push(trace_row(&slot.observation, &action, s.reward, option));
            }
            let over = call_step(agent, tally, &mut *slot.env, i, episode, &slot.observation, &action, &s)?;
            if over {
                finished.push(finish(slot.episode.take().expect("in an episode"), *tally.step));
            }
        }
        Ok(finished)
    }
}

/// One row of an eval trace ([`Finished::trace`]).
fn trace_row(observation: &[f64], action: &Action, reward: f64, option: f64) -> Vec<f64> {
    let mut row = Vec::with_capacity(observation.len() + 10);
    crate::env::push_step(&mut row, observation, action, reward);
    row.push(option);
    row
}

/// Asks the meta-controller for the next option; false when none may start.
fn start_call(
    agent: &mut Agent<'_>,
    tally: &mut Tally<'_>,
    stream: usize,
    episode: &mut Episode,
    observation: &[f64],
) -> bool {
    let Some(h) = agent.hierarchy.as_deref_mut() else {
        // The flat agent: one call that lasts the episode.
        episode.call = Some(Call::new(Choice::call(0), &episode.state, observation));
        return true;
    };
    let allowed = h.amdp.allowed(&episode.state);
    let at = Decision {
        stream,
        state: &episode.state,
        observation,
        allowed: &allowed,
        previous: episode.last_option,
        step: *tally.step,
        phase: agent.mode.phase(),
    };
    let Some(choice) = h.meta.choose(&at, tally.rng) else { return false };
    episode.options_run += 1;
    episode.call = Some(Call::new(choice, &episode.state, observation));
    true
}

/// One step of the call running in one simulator, Algorithm 1's inner loop: the learner of the
/// call's option records it (paid the option's intrinsic reward, its trajectory ending at the
/// subgoal, a lost life, a fall or the option's timeout) and shares it with the options whose
/// subgoals it reached; the step counts toward the episode; and the call ends where its option
/// ended, the meta-controller learning of it. The flat agent's call is one that lasts the
/// episode: paid the simulator's own reward, it never reaches a subgoal or times out, and a lost
/// life ends its learner's trajectory while the episode goes on. True when the episode is over.
#[allow(clippy::too_many_arguments)]
fn call_step(
    agent: &mut Agent<'_>,
    tally: &mut Tally<'_>,
    env: &mut dyn Env,
    stream: usize,
    episode: &mut Episode,
    obs: &[f64],
    action: &Action,
    s: &Step,
) -> Result<bool> {
    let config = agent.config;
    let call = episode.call.as_mut().expect("a call is running");
    let (o, acting_only) = (call.choice.option, call.choice.acting_only);
    let next = env.observation().to_vec();
    let lost = episode.life.lost(obs, &next);
    let success = env.is_success(s);
    // A simulator without lives fails by ending its episode otherwise (the ant falls); the
    // room's game over is its last life lost.
    let fell = env.is_failure(s) && !episode.life.has_lives();
    let reached = match agent.hierarchy.as_deref() {
        Some(h) => h.amdp.options[o].reached(&h.amdp, &next) && !acting_only,
        None => false,
    };
    let timeout = if agent.hierarchy.is_some() { config.option_timeout } else { u32::MAX };
    let learning = matches!(agent.mode, Mode::Train);
    if learning && !acting_only {
        let reward = match agent.hierarchy.as_deref() {
            Some(h) => option_reward(config, h, o, (obs, &next), reached, lost || fell),
            None => flat_reward(config, (obs, &next), action, s),
        };
        let end = if reached || s.terminated || lost {
            StepEnd::Terminal
        } else if s.truncated || call.k + 1 >= timeout || *tally.step + 1 >= tally.budget {
            StepEnd::Truncated
        } else {
            StepEnd::Continues
        };
        let learner = &mut agent.learners[o];
        learner.record(
            stream,
            &Transition { observation: obs, action, reward, next_observation: &next, end },
            tally.rng,
        );
        if let (Some(h), true, Action::Discrete(a)) = (agent.hierarchy.as_deref(), learner.accepts_shared(), action) {
            episode.segment.record(obs, *a, &next);
            let amdp = &h.amdp;
            let others: Vec<usize> = amdp.newly_reached(obs, &next).into_iter().filter(|&p| p != o).collect();
            if !others.is_empty() || reached {
                share(&mut episode.segment, &others, amdp, agent.learners);
            }
        }
    }
    if let (Some(h), false) = (agent.hierarchy.as_deref(), learning) {
        let amdp = &h.amdp;
        episode.reached.extend((0..amdp.options.len()).filter(|&p| amdp.options[p].reached(amdp, &next)));
    }
    call.discounted += config.meta_params.gamma.powi(call.k as i32) * s.reward;
    call.extrinsic += s.reward;
    episode.ret += s.reward;
    episode.success |= success;
    call.k += 1;
    episode.length += 1;
    *tally.step += 1;
    // The flat agent's call goes on to the episode's end.
    let Some(h) = agent.hierarchy.as_deref() else { return Ok(s.done() || *tally.step >= tally.budget) };
    let amdp = &h.amdp;
    episode.state = amdp.next_state(&episode.state, &next);
    let mut over = s.done();
    let mut terminated = s.terminated;
    let mut respawned = false;
    if lost && !s.done() {
        let (tracing, option, trace) =
            (matches!(agent.mode, Mode::Eval { trace: true, .. }), o as f64, &mut episode.trace);
        let (waited, ended) = episode.life.wait_out(env, |before, action, reward| {
            if tracing {
                trace.push(trace_row(before, action, reward, option));
            }
        })?;
        // The animation's steps count: the call lasted them (the SMDP discount).
        call.k += waited as u32;
        episode.length += waited;
        *tally.step += waited;
        over |= ended.is_some();
        terminated |= ended.is_some_and(|e| e.terminated);
        episode.state = episode.life.respawned(amdp, &episode.state, env.observation());
        episode.segment.clear();
        respawned = true;
    }
    if reached || lost || over || call.k >= config.option_timeout || *tally.step >= tally.budget {
        let end = if reached {
            OptionEnd::Reached
        } else if lost {
            OptionEnd::LostLife
        } else if fell {
            OptionEnd::Fell
        } else if over {
            OptionEnd::EpisodeOver
        } else if call.k >= config.option_timeout {
            OptionEnd::TimedOut
        } else {
            OptionEnd::Budget
        };
        let call = episode.call.take().expect("an option is running");
        end_call(agent, tally, stream, episode, call, CallEnd { end, over, terminated }, env.observation());
        if respawned {
            h_meta(agent).respawned(stream, &episode.state);
        }
        return Ok(over || *tally.step >= tally.budget);
    }
    Ok(false)
}

/// How an option call ended.
#[derive(Debug, Clone, Copy)]
struct CallEnd {
    end: OptionEnd,
    /// The episode is over (terminated or truncated).
    over: bool,
    /// The episode terminated (not a step limit's truncation).
    terminated: bool,
}

/// An option call is over (`how`) at `observation`: its row of options.csv, the best networks,
/// the option's learner (in training) and the meta-controller learn of it.
fn end_call(
    agent: &mut Agent<'_>,
    tally: &mut Tally<'_>,
    stream: usize,
    episode: &mut Episode,
    call: Call,
    how: CallEnd,
    observation: &[f64],
) {
    let CallEnd { end, over, terminated } = how;
    let Some(h) = agent.hierarchy.as_deref_mut() else { return };
    let reached = end == OptionEnd::Reached;
    episode.reached_count += u64::from(reached);
    // Where this call started is where the last one left the agent.
    let started_at_subgoal = std::mem::replace(&mut episode.at_subgoal, reached);
    let (o, acting_only) = (call.choice.option, call.choice.acting_only);
    episode.last_option = Some(o);
    // Eval keeps them too: how its calls ended is why its episodes failed.
    tally.option_calls.push(OptionRecord {
        step: *tally.step,
        episode: episode.number,
        option: o,
        end,
        length: call.k,
        acting_only,
        state: call.start.clone(),
    });
    let learn = matches!(agent.mode, Mode::Train);
    if learn && !acting_only {
        agent.learners[o].call_ended(reached);
        if h.best.record(o, reached) {
            h.kept[o] = Some(agent.learners[o].weights());
        }
    }
    let outcome = CallOutcome {
        stream,
        amdp: &h.amdp,
        choice: call.choice,
        start: &call.start,
        start_observation: &call.start_observation,
        started_at_subgoal,
        reached,
        discounted_reward: call.discounted,
        extrinsic_reward: call.extrinsic,
        duration: call.k,
        next_state: &episode.state,
        next_observation: observation,
        terminated,
        lost_life: end == OptionEnd::LostLife,
        over,
        learn,
    };
    h.meta.call_ended(&outcome, tally.rng);
}

/// The meta-controller of an agent with a hierarchy.
fn h_meta<'a>(agent: &'a mut Agent<'_>) -> &'a mut dyn MetaController {
    &mut *agent.hierarchy.as_deref_mut().expect("an option step has a hierarchy").meta
}

/// What an option's learner is paid for a step from `obs` to `next`: the meta-controller's own
/// critic (h-DQN), else the abstract MDP's intrinsic reward less the death penalty (a life lost,
/// a fall) and the tilt's cost.
fn option_reward(
    config: &TrainConfig,
    h: &Hierarchy,
    o: usize,
    (obs, next): (&[f64], &[f64]),
    reached: bool,
    failed: bool,
) -> f64 {
    h.meta.critic(reached, failed).unwrap_or_else(|| {
        let penalty = if failed { config.death_penalty } else { 0.0 };
        h.amdp.options[o].intrinsic_reward(&h.amdp, obs, next) - penalty - shaping::tilt_cost(config, next)
    })
}

/// What the flat agent's learner is paid for a step: the reward ([`flat_learner_reward`]: its
/// sign in the room and the game), and for continuous actions (the maze) its shaping and the
/// tilt's cost.
fn flat_reward(config: &TrainConfig, (obs, next): (&[f64], &[f64]), action: &Action, s: &Step) -> f64 {
    let reward = flat_learner_reward(config.simulator(), s.reward);
    match action {
        Action::Discrete(_) => reward,
        Action::Continuous(_) => {
            reward + shaping::toward_goal(config, obs, next, s.terminated) - shaping::tilt_cost(config, next)
        }
    }
}

/// Gives the steps since the last subgoal to every option in `to` (with its intrinsic reward).
fn share(segment: &mut SharedSegment, to: &[usize], amdp: &AbstractMdp, learners: &mut [Box<dyn OptionLearner>]) {
    let mut shared: Vec<(usize, Experience)> = Vec::new();
    segment.share_with(
        to,
        |o, e| shared.push((o, e)),
        |o, before, after| amdp.options[o].intrinsic_reward(amdp, before, after),
    );
    for (o, e) in shared {
        learners[o].share(e);
    }
}

fn finish(episode: Episode, step: u64) -> Finished {
    Finished {
        record: EpisodeRecord {
            step,
            episode: episode.number,
            ret: episode.ret,
            length: episode.length,
            success: episode.success,
            options_run: episode.options_run,
            subgoals_reached: episode.reached_count,
        },
        reached: episode.reached,
        trace: episode.trace,
    }
}

//! h-DQN (Kulkarni et al. 2016), the paper's baseline, on the same subgoals as the hierarchical
//! agent: a DQN meta-controller that picks a subgoal from the observation, and ONE controller
//! DQN shared by all subgoals that sees the observation with the chosen subgoal appended
//! (one-hot), rewarded by an internal critic for reaching it. Read top to bottom:
//! [`HdqnParams`] (their reference code's values, github mrkulk/hierarchical-deep-RL), the
//! critic ([`HdqnParams::critic`]), the meta-controller's exploration and choice, and
//! [`HdqnMeta`], the meta-controller as a [`MetaController`], and [`GoalController`], the
//! shared controller as one [`OptionLearner`] per subgoal, so that call-and-return,
//! checkpoints and eval treat them as any meta-controller and option learner.
//!
//! As their reference code runs it, by default: both epsilons 0.1 throughout (its `eGreedy`
//! sets 0.1 for the meta-controller and for every goal-conditioned action; the paper's annealing
//! and the success-rate rule for the controller, a TODO in that code, are `meta_epsilon_start`
//! and `goal_epsilon = "success_rate"`), the meta-controller's greedy choice breaking ties at
//! random and never the subgoal just called (`repeat_subgoal`), and the controller's input the
//! observation, the goal's position and its one-hot flag (`goal_input`). What is not theirs is
//! listed in configs/room-hdqn.toml.

use std::collections::VecDeque;
use std::path::Path;
use std::sync::{Arc, Mutex};

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::dqn::{Dqn, DqnParams};
use super::learner::{EvalPolicy, OptionLearner, Transition};
use super::meta::{CallOutcome, Choice, Decision, MetaController, Phase};
use super::tensors::{Array, TensorFile};
use crate::env::Action;
use crate::error::{Error, Result};

/// Calls a subgoal's success rate is taken over, for its controller epsilon.
pub const GOAL_WINDOW: usize = 100;

/// How a subgoal's controller explores.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GoalEpsilon {
    /// `goal_epsilon_floor` throughout (their reference code: 0.1).
    Fixed,
    /// 1 minus the goal's success rate over its last 100 calls, at least `goal_epsilon_floor`
    /// (their paper's text; a TODO in their code).
    SuccessRate,
}

/// What the shared controller sees of its goal, after the observation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GoalInput {
    /// The goal's one-hot flag only.
    Flag,
    /// The goal's position, then its one-hot flag (their reference code concatenates the goal
    /// object's coordinates and its index): per observation feature, the subgoal's centre
    /// where its factor has that feature, 0 elsewhere.
    PositionAndFlag,
}

/// h-DQN's settings (config table `[hdqn]`; the controller's DQN is `[dqn]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HdqnParams {
    /// The meta-controller's DQN: observation in, one Q-value per subgoal out; it learns from
    /// each call's summed extrinsic reward.
    pub meta: DqnParams,
    /// The internal critic's reward for reaching the chosen subgoal (their code: 50; their
    /// paper says 1).
    pub reached_reward: f64,
    /// The critic's reward for every other step (their code: -0.1).
    pub step_reward: f64,
    /// The critic's reward for a step that loses a life (their code: -200).
    pub failure_reward: f64,
    /// The meta-controller's epsilon at the start (their code: 0.1; their paper: 1).
    pub meta_epsilon_start: f64,
    /// Environment steps over which the meta-controller's epsilon falls from
    /// `meta_epsilon_start` to 0.1.
    pub meta_epsilon_steps: u64,
    /// How a subgoal's controller explores.
    pub goal_epsilon: GoalEpsilon,
    /// A subgoal's controller epsilon (`fixed`), or the least it gets (`success_rate`).
    pub goal_epsilon_floor: f64,
    /// The meta-controller may call the subgoal its last call ran (their code: never, random or
    /// greedy, unless it is the only one allowed here).
    pub repeat_subgoal: bool,
    /// What the controller sees of its goal.
    pub goal_input: GoalInput,
    /// Steps of controller pretraining before the run: subgoals drawn uniformly, the
    /// meta-controller neither acts nor learns (the seed paper's comparison: 2.5M). The run's
    /// `steps` come after them.
    pub pretrain_steps: u64,
}

impl Default for HdqnParams {
    fn default() -> Self {
        HdqnParams {
            meta: DqnParams {
                learning_rate: 5e-4,
                batch_size: 128,
                buffer_size: 50_000,
                learning_starts: 100,
                train_freq: 1,
                target_update: 1_000,
                // Their TransitionTable_priority: a fifth of the samples from rewarded episodes.
                rewarded_fraction: 0.2,
                ..DqnParams::default()
            },
            reached_reward: 50.0,
            step_reward: -0.1,
            failure_reward: -200.0,
            meta_epsilon_start: 0.1,
            meta_epsilon_steps: 200_000,
            goal_epsilon: GoalEpsilon::Fixed,
            goal_epsilon_floor: 0.1,
            repeat_subgoal: false,
            goal_input: GoalInput::PositionAndFlag,
            pretrain_steps: 0,
        }
    }
}

impl HdqnParams {
    /// Checks the parameters: `Err((key, what is wrong))` names the first bad one.
    pub fn check(&self) -> std::result::Result<(), (String, String)> {
        self.meta.check().map_err(|(k, m)| (format!("meta.{k}"), m))?;
        let finite = [self.reached_reward, self.step_reward, self.failure_reward].iter().all(|x| x.is_finite());
        if !finite {
            return Err(("reached_reward".into(), "the critic's rewards must be finite numbers".into()));
        }
        if !(0.0..=1.0).contains(&self.goal_epsilon_floor) {
            return Err(("goal_epsilon_floor".into(), "must lie in [0, 1]".into()));
        }
        if !(0.0..=1.0).contains(&self.meta_epsilon_start) {
            return Err(("meta_epsilon_start".into(), "must lie in [0, 1]".into()));
        }
        if self.meta_epsilon_steps == 0 {
            return Err(("meta_epsilon_steps".into(), "must be at least 1".into()));
        }
        Ok(())
    }

    /// The internal critic: the controller's reward for a step that `reached` the chosen
    /// subgoal or `failed` (a life lost).
    pub fn critic(&self, reached: bool, failed: bool) -> f64 {
        if failed {
            self.failure_reward
        } else if reached {
            self.reached_reward
        } else {
            self.step_reward
        }
    }

    /// The meta-controller's epsilon after `steps` environment steps of the run proper.
    pub fn meta_epsilon(&self, steps: u64) -> f64 {
        let f = (steps as f64 / self.meta_epsilon_steps as f64).min(1.0);
        self.meta_epsilon_start + (0.1 - self.meta_epsilon_start) * f
    }
}

/// The meta-controller's choice among `allowed` subgoals but `excluded` (unless it is the only
/// one): uniform with probability `epsilon`, else the highest Q-value, ties broken at random
/// (their code's `greedy`; before any reward every value is noise around 0, and the first of
/// equals would be one subgoal for a whole run).
pub fn choose_subgoal(
    meta: &Dqn,
    observation: &[f64],
    allowed: &[usize],
    excluded: Option<usize>,
    epsilon: f64,
    rng: &mut impl Rng,
) -> Option<usize> {
    let mut candidates: Vec<usize> = allowed.iter().copied().filter(|&o| Some(o) != excluded).collect();
    if candidates.is_empty() {
        candidates = allowed.to_vec();
    }
    if candidates.is_empty() {
        return None;
    }
    if rng.gen::<f64>() < epsilon {
        return Some(candidates[rng.gen_range(0..candidates.len())]);
    }
    let q = meta.q_values(observation);
    let best = candidates.iter().map(|&o| q[o]).fold(f32::NEG_INFINITY, f32::max);
    let ties: Vec<usize> = candidates.into_iter().filter(|&o| q[o] == best).collect();
    Some(ties[rng.gen_range(0..ties.len())])
}

/// The file of the meta-controller's network, in a finished run's options/ (its full state,
/// replay and optimiser included, in a checkpoint).
pub const META_CONTROLLER: &str = "meta.safetensors";

/// h-DQN's meta-controller: a DQN from the observation to one Q-value per subgoal, learning
/// from each call's summed extrinsic reward; during pretraining subgoals are drawn uniformly
/// and it neither acts nor learns.
pub struct HdqnMeta {
    params: HdqnParams,
    dqn: Dqn,
}

impl HdqnMeta {
    /// The meta-controller `dqn` (its settings are `params.meta`).
    pub fn new(params: HdqnParams, dqn: Dqn) -> Self {
        HdqnMeta { params, dqn }
    }
}

impl MetaController for HdqnMeta {
    fn choose(&mut self, at: &Decision<'_>, rng: &mut ChaCha8Rng) -> Option<Choice> {
        let pretraining = at.step < self.params.pretrain_steps;
        let epsilon = match at.phase {
            // Pretraining: subgoals drawn uniformly for the controller to learn.
            Phase::Train if pretraining => {
                let allowed = at.allowed;
                return (!allowed.is_empty()).then(|| Choice {
                    option: allowed[rng.gen_range(0..allowed.len())],
                    acting_only: false,
                    teaches: false,
                });
            }
            Phase::Train => self.params.meta_epsilon(at.step - self.params.pretrain_steps),
            Phase::Eval { epsilon } => epsilon,
        };
        let excluded = if self.params.repeat_subgoal { None } else { at.previous };
        choose_subgoal(&self.dqn, at.observation, at.allowed, excluded, epsilon, rng).map(|option| Choice {
            option,
            acting_only: false,
            teaches: !pretraining,
        })
    }

    fn call_ended(&mut self, call: &CallOutcome<'_>, rng: &mut ChaCha8Rng) {
        if call.learn && call.choice.teaches {
            let t = meta_transition(
                call.start_observation,
                call.choice.option,
                call.extrinsic_reward,
                call.next_observation,
                call.over,
            );
            self.dqn.observe(t, rng);
        }
    }

    fn critic(&self, reached: bool, failed: bool) -> Option<f64> {
        Some(self.params.critic(reached, failed))
    }

    fn checkpoint(&self, dir: &Path) -> Result<()> {
        self.dqn.checkpoint(&dir.join(META_CONTROLLER))
    }

    fn restore(&mut self, dir: &Path) -> Result<()> {
        self.dqn.restore(&dir.join(META_CONTROLLER))
    }

    fn save(&self, run_dir: &Path) -> Result<()> {
        self.dqn.weights().write(&run_dir.join("options").join(META_CONTROLLER))
    }

    fn load(&mut self, run_dir: &Path) -> Result<()> {
        self.dqn.load(&run_dir.join("options").join(META_CONTROLLER))
    }
}

/// A subgoal's centre as values at their observation indices (what
/// [`GoalInput::PositionAndFlag`] shows the controller).
pub type GoalPosition = Vec<(usize, f64)>;

/// The shared controller as the learner of subgoal `goal`: its inputs are the observation, the
/// goal's position (with [`GoalInput::PositionAndFlag`]) and its one-hot flag; its epsilon is
/// [`HdqnParams::goal_epsilon`]'s.
pub struct GoalController {
    shared: Arc<Mutex<Dqn>>,
    goal: usize,
    goals: usize,
    /// What follows the observation in the input: the position block, then the one-hot flags
    /// (the same every step, so made once).
    goal_inputs: Vec<f64>,
    rule: GoalEpsilon,
    floor: f64,
    recent: VecDeque<bool>,
}

impl GoalController {
    /// One learner per goal (`positions`, one per goal) over one controller `dqn`, whose inputs
    /// are [`GoalController::input`]'s: the `features` observation values, with
    /// [`GoalInput::PositionAndFlag`] `features` more for the goal's position, then the goal flags.
    pub fn for_each_goal(
        dqn: Dqn,
        positions: Vec<GoalPosition>,
        features: usize,
        params: &HdqnParams,
    ) -> Vec<GoalController> {
        let shared = Arc::new(Mutex::new(dqn));
        let goals = positions.len();
        positions
            .into_iter()
            .enumerate()
            .map(|(goal, position)| {
                let mut goal_inputs = Vec::new();
                if params.goal_input == GoalInput::PositionAndFlag {
                    goal_inputs.resize(features, 0.0);
                    for (i, value) in position {
                        goal_inputs[i] = value;
                    }
                }
                goal_inputs.extend((0..goals).map(|g| f64::from(u8::from(g == goal))));
                GoalController {
                    shared: Arc::clone(&shared),
                    goal,
                    goals,
                    goal_inputs,
                    rule: params.goal_epsilon,
                    floor: params.goal_epsilon_floor,
                    recent: VecDeque::new(),
                }
            })
            .collect()
    }

    /// The controller's input: `observation`, the goal's position block (its centre's values
    /// at their features, 0 at the others), then the goals' one-hot flags.
    pub fn input(&self, observation: &[f64]) -> Vec<f64> {
        [observation, &self.goal_inputs].concat()
    }

    /// The goal's controller epsilon: the floor (`fixed`), or 1 minus its success rate over its
    /// last calls, at least the floor (`success_rate`; 1 before any call).
    pub fn epsilon(&self) -> f64 {
        if self.rule == GoalEpsilon::Fixed {
            return self.floor;
        }
        if self.recent.is_empty() {
            return 1.0;
        }
        let rate = self.recent.iter().filter(|&&r| r).count() as f64 / self.recent.len() as f64;
        (1.0 - rate).max(self.floor)
    }

    fn dqn(&self) -> std::sync::MutexGuard<'_, Dqn> {
        self.shared.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

impl OptionLearner for GoalController {
    fn act(&mut self, _stream: usize, observation: &[f64], rng: &mut ChaCha8Rng) -> Action {
        let x = self.input(observation);
        Action::Discrete(self.dqn().act_with(&x, self.epsilon(), rng))
    }

    fn record(&mut self, stream: usize, t: &Transition<'_>, rng: &mut ChaCha8Rng) {
        let (x, next) = (self.input(t.observation), self.input(t.next_observation));
        let mut dqn = self.dqn();
        OptionLearner::record(&mut *dqn, stream, &Transition { observation: &x, next_observation: &next, ..*t }, rng);
    }

    fn call_ended(&mut self, reached: bool) {
        self.recent.push_back(reached);
        if self.recent.len() > GOAL_WINDOW {
            self.recent.pop_front();
        }
    }

    fn act_eval(&self, observation: &[f64], policy: EvalPolicy, rng: &mut ChaCha8Rng) -> Action {
        let epsilon = match policy {
            EvalPolicy::Epsilon(epsilon) => epsilon,
            // Its epsilon comes from its recent calls, not its steps.
            EvalPolicy::AsTrained { .. } => self.epsilon(),
        };
        Action::Discrete(self.dqn().act_with(&self.input(observation), epsilon, rng))
    }

    fn steps(&self) -> u64 {
        self.dqn().steps()
    }

    fn weights(&self) -> TensorFile {
        let mut file = self.dqn().weights().to_file();
        file.metadata.insert(
            "goal".into(),
            format!("{} of {} (the last {} inputs are the one-hot goal)", self.goal, self.goals, self.goals),
        );
        file
    }

    fn load(&mut self, path: &Path) -> Result<()> {
        self.dqn().load(path)
    }

    fn read_weights(&self, path: &Path) -> Result<TensorFile> {
        Ok(self.dqn().read_weights(path)?.to_file())
    }

    /// Goal 0 writes the shared controller; every goal its recent outcomes.
    fn checkpoint(&self, path: &Path) -> Result<()> {
        if self.goal == 0 {
            self.dqn().checkpoint(&path.with_extension("controller.safetensors"))?;
        }
        let mut file = TensorFile::default();
        file.insert("recent", Array::i64(self.recent.iter().map(|&r| i64::from(r)).collect()));
        file.write(path)
    }

    fn restore(&mut self, path: &Path) -> Result<()> {
        if self.goal == 0 {
            self.dqn().restore(&path.with_extension("controller.safetensors"))?;
        }
        let file = TensorFile::read(path)?;
        let recent = file.i64("recent").map_err(|e| Error::unusable(path, e))?;
        self.recent = recent.iter().map(|&r| r != 0).collect();
        Ok(())
    }
}

/// The meta-controller's experience of one call: from the observation it chose at, the summed
/// extrinsic reward, to the observation the call ended at.
pub fn meta_transition(
    start: &[f64],
    subgoal: usize,
    reward: f64,
    end: &[f64],
    over: bool,
) -> super::replay::Experience {
    super::replay::Experience {
        observation: start.to_vec(),
        action: subgoal,
        reward,
        next_observation: end.to_vec(),
        done: over,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::learner::StepEnd;
    use crate::env::ObservationSpace;
    use rand::SeedableRng;

    /// A controller over observations (x, y) whose goal `g` is at x = g (factor x only), seeing
    /// the goal as `params.goal_input` says.
    fn controller_with(goals: usize, params: &HdqnParams) -> Vec<GoalController> {
        let space = ObservationSpace { names: &["x", "y"], low: vec![0.0, 0.0], high: vec![10.0, 10.0] };
        let mut names: Vec<String> = space.names.iter().map(|n| n.to_string()).collect();
        let (mut low, mut high) = (space.low.clone(), space.high.clone());
        if params.goal_input == GoalInput::PositionAndFlag {
            names.extend(["goal_x".to_owned(), "goal_y".to_owned()]);
            low.extend([0.0, 0.0]);
            high.extend([10.0, 10.0]);
        }
        names.extend((0..goals).map(|g| format!("goal_{g}")));
        low.extend(vec![0.0; goals]);
        high.extend(vec![1.0; goals]);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let dqn = Dqn::with_inputs(DqnParams::default(), &names, &low, &high, 3, &mut rng);
        let positions = (0..goals).map(|g| vec![(0, g as f64)]).collect();
        GoalController::for_each_goal(dqn, positions, 2, params)
    }

    fn controller(goals: usize) -> Vec<GoalController> {
        controller_with(goals, &HdqnParams { goal_input: GoalInput::Flag, ..HdqnParams::default() })
    }

    #[test]
    fn the_critic_pays_the_reference_codes_values() {
        let p = HdqnParams::default();
        assert_eq!(p.critic(true, false), 50.0);
        assert_eq!(p.critic(false, false), -0.1);
        assert_eq!(p.critic(true, true), -200.0);
        assert_eq!(p.meta_epsilon(0), 0.1, "their code: 0.1 throughout");
        let paper = HdqnParams { meta_epsilon_start: 1.0, ..p };
        assert_eq!(paper.meta_epsilon(0), 1.0);
        assert!((paper.meta_epsilon(100_000) - 0.55).abs() < 1e-12);
        assert!((paper.meta_epsilon(1_000_000) - 0.1).abs() < 1e-12);
    }

    /// Their code's controller input: the observation, the goal object's position, its index.
    #[test]
    fn each_goal_sees_its_position_and_flag() {
        let goals = controller_with(3, &HdqnParams::default());
        assert_eq!(goals[2].input(&[4.0, 5.0]), vec![4.0, 5.0, 2.0, 0.0, 0.0, 0.0, 1.0]);
        assert_eq!(goals[1].input(&[4.0, 5.0]), vec![4.0, 5.0, 1.0, 0.0, 0.0, 1.0, 0.0]);
    }

    /// One network for every goal, told apart by the goal's flag in its input.
    #[test]
    fn each_goal_sees_its_one_hot_flag_and_shares_one_network() {
        let goals = controller(3);
        assert_eq!(goals[1].input(&[2.0, 3.0]), vec![2.0, 3.0, 0.0, 1.0, 0.0]);
        assert_eq!(goals[2].input(&[2.0, 3.0]), vec![2.0, 3.0, 0.0, 0.0, 1.0]);
        let q = |g: &GoalController| g.dqn().q_values(&g.input(&[2.0, 3.0]));
        assert_ne!(q(&goals[0]), q(&goals[1]), "the goal flag changes the Q-values");
        assert!(Arc::ptr_eq(&goals[0].shared, &goals[2].shared));
        // A step recorded through goal 1 is the shared network's step.
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mut g1 = controller(3).swap_remove(1);
        let t = Transition {
            observation: &[1.0, 1.0],
            action: &Action::Discrete(2),
            reward: -0.1,
            next_observation: &[1.0, 2.0],
            end: StepEnd::Continues,
        };
        OptionLearner::record(&mut g1, 0, &t, &mut rng);
        assert_eq!(OptionLearner::steps(&g1), 1);
    }

    /// Their code's controller epsilon is 0.1, whatever the goal's calls did.
    #[test]
    fn a_goals_epsilon_is_fixed_by_default() {
        let mut goals = controller_with(2, &HdqnParams::default());
        assert_eq!(goals[0].epsilon(), 0.1);
        goals[0].call_ended(false);
        assert_eq!(goals[0].epsilon(), 0.1);
    }

    /// With `success_rate`, each goal's epsilon is 1 minus its recent success rate, floored.
    #[test]
    fn a_goals_epsilon_follows_its_success_rate() {
        let params =
            HdqnParams { goal_epsilon: GoalEpsilon::SuccessRate, goal_input: GoalInput::Flag, ..HdqnParams::default() };
        let mut goals = controller_with(2, &params);
        assert_eq!(goals[0].epsilon(), 1.0);
        for r in [true, false, true, true] {
            goals[0].call_ended(r);
        }
        assert!((goals[0].epsilon() - 0.25).abs() < 1e-12);
        for _ in 0..200 {
            goals[0].call_ended(true);
        }
        assert_eq!(goals[0].recent.len(), GOAL_WINDOW);
        assert_eq!(goals[0].epsilon(), 0.1);
        assert_eq!(goals[1].epsilon(), 1.0, "each goal its own");
    }

    #[test]
    fn the_meta_controller_chooses_among_allowed_subgoals() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let space = ObservationSpace { names: &["x", "y"], low: vec![0.0, 0.0], high: vec![10.0, 10.0] };
        let meta = Dqn::new(DqnParams::default(), &space, 4, &mut rng);
        let q = meta.q_values(&[1.0, 1.0]);
        let greedy = choose_subgoal(&meta, &[1.0, 1.0], &[1, 3], None, 0.0, &mut rng).unwrap();
        assert_eq!(greedy, if q[3] > q[1] { 3 } else { 1 });
        for _ in 0..50 {
            assert!([1, 3].contains(&choose_subgoal(&meta, &[1.0, 1.0], &[1, 3], None, 1.0, &mut rng).unwrap()));
        }
        assert_eq!(choose_subgoal(&meta, &[1.0, 1.0], &[], None, 0.5, &mut rng), None);
        // Never the subgoal just called, greedy or not, unless it is the only one.
        let other = if greedy == 3 { 1 } else { 3 };
        for epsilon in [0.0, 1.0] {
            for _ in 0..50 {
                assert_eq!(choose_subgoal(&meta, &[1.0, 1.0], &[1, 3], Some(greedy), epsilon, &mut rng), Some(other));
            }
        }
        assert_eq!(choose_subgoal(&meta, &[1.0, 1.0], &[3], Some(3), 0.0, &mut rng), Some(3));
    }

    /// Regression (issue 31): the greedy choice was the first of equal Q-values, so a network
    /// whose values tie (all 0 before it learns anything) called one subgoal for a whole run;
    /// their code breaks ties at random.
    #[test]
    fn the_meta_controller_breaks_ties_at_random() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let space = ObservationSpace { names: &["x"], low: vec![0.0], high: vec![1.0] };
        let mut meta = Dqn::new(DqnParams::default(), &space, 3, &mut rng);
        let dir = tempfile::tempdir().unwrap();
        let mut zeros = meta.weights().to_file();
        for array in zeros.arrays.values_mut() {
            if let crate::agent::tensors::Values::F32(v) = &mut array.values {
                v.fill(0.0);
            }
        }
        zeros.write(&dir.path().join("w.safetensors")).unwrap();
        meta.load(&dir.path().join("w.safetensors")).unwrap();
        assert!(meta.q_values(&[0.5]).iter().all(|&q| q == 0.0));
        let mut counts = [0; 3];
        for _ in 0..300 {
            counts[choose_subgoal(&meta, &[0.5], &[0, 1, 2], None, 0.0, &mut rng).unwrap()] += 1;
        }
        assert!(counts.iter().all(|&c| c > 60), "{counts:?}");
    }
}

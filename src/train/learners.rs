//! The learners of a run, one per option (or the flat agent's one): DQN for a simulator with
//! discrete actions (the room), PPO for continuous ones (the maze). Their initial weights come
//! from the seed's own stream; DQN options get their return bounds and the demonstrations'
//! experiences here; h-DQN's one shared controller is one learner per subgoal too. The
//! meta-controller that `meta` names is made here too ([`meta_controller`]).

use std::borrow::Cow;
use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::rollout::Hierarchy;
use super::{demos, MetaKind, TrainConfig};
use crate::agent::dqn::Dqn;
use crate::agent::egocentric::{self, EgocentricTarget};
use crate::agent::hdqn::{GoalController, GoalInput, GoalPosition, HdqnMeta};
use crate::agent::learner::{OptionLearner, PpoOption};
use crate::agent::meta::{Fixed, MetaController, PolicyReuse, QLearning};
use crate::agent::ppo::Ppo;
use crate::amdp::{AbstractMdp, SubgoalOption};
use crate::env::{ActionSpace, Env, ObservationSpace};
use crate::error::{Error, Result};

/// The file name (without extension) of an option's learner: its id, `/` made `_`.
pub fn learner_name(option: &SubgoalOption) -> String {
    option.id.replace('/', "_")
}

/// The learners' names, as their weights files are named: each option's, or `flat`.
pub fn learner_names(amdp: Option<&AbstractMdp>) -> Vec<String> {
    match amdp {
        None => vec!["flat".to_owned()],
        Some(amdp) => amdp.options.iter().map(learner_name).collect(),
    }
}

/// What a run acts with, fresh: the abstract MDP's hierarchy with its meta-controller (`None`:
/// the flat agent), the learners' names and the learners. Training and eval both start here.
pub(super) struct Agents {
    pub hierarchy: Option<Hierarchy>,
    pub names: Vec<String>,
    pub learners: Vec<Box<dyn OptionLearner>>,
}

/// [`Agents`] for `config` over `env`, with the demonstrations when `with_demos` (training).
pub(super) fn agents(config: &TrainConfig, env: &dyn Env, with_demos: bool) -> Result<Agents> {
    let amdp = config.abstract_mdp(env)?;
    let learners = build(config, env, amdp.as_ref(), with_demos)?;
    let names = learner_names(amdp.as_ref());
    let hierarchy = amdp.and_then(|amdp| Some(Hierarchy::new(meta_controller(config, env, &amdp)?, amdp)));
    Ok(Agents { hierarchy, names, learners })
}

/// The meta-controller `config.meta` names over `amdp` (`None`: the flat agent has none).
/// h-DQN's network starts from the seed's fourth stream.
pub fn meta_controller(config: &TrainConfig, env: &dyn Env, amdp: &AbstractMdp) -> Option<Box<dyn MetaController>> {
    let params = config.meta_params.clone();
    Some(match config.meta {
        MetaKind::Flat => return None,
        MetaKind::QLearning => Box::new(QLearning::for_amdp(params, amdp)),
        MetaKind::PolicyReuse => Box::new(PolicyReuse::new(config.policy_reuse.clone(), params, amdp)),
        MetaKind::Fixed => Box::new(Fixed::new(amdp)),
        MetaKind::Hdqn => {
            let mut init = ChaCha8Rng::seed_from_u64(config.seed);
            init.set_stream(3);
            let dqn = Dqn::new(config.hdqn.meta.clone(), &env.observation_space(), amdp.options.len(), &mut init);
            Box::new(HdqnMeta::new(config.hdqn.clone(), dqn))
        }
    })
}

/// Fresh learners for `config` over `env` (one per option of `amdp`, or one flat learner),
/// with the demonstrations' experiences when `with_demos` and the config names them.
pub fn build(
    config: &TrainConfig,
    env: &dyn Env,
    amdp: Option<&AbstractMdp>,
    with_demos: bool,
) -> Result<Vec<Box<dyn OptionLearner>>> {
    let count = learner_names(amdp).len();
    let space = env.observation_space();
    // The networks' initial weights, from their own stream of the seed.
    let mut init = ChaCha8Rng::seed_from_u64(config.seed);
    init.set_stream(1);
    match env.action_space() {
        ActionSpace::Discrete(names) if config.meta == MetaKind::Hdqn => {
            // One controller for every subgoal: the observation, the goal's position (scaled as
            // the observation's features), then the goal's one-hot flags.
            let amdp = amdp.ok_or_else(|| Error::Usage("h-DQN needs an amdp.json".into()))?;
            let positions: Vec<GoalPosition> =
                amdp.options.iter().map(|o| o.target_in_observation(amdp).collect()).collect();
            let mut inputs: Vec<String> = space.names.iter().map(|n| n.to_string()).collect();
            let (mut low, mut high) = (space.low.clone(), space.high.clone());
            if config.hdqn.goal_input == GoalInput::PositionAndFlag {
                inputs.extend(space.names.iter().map(|n| format!("goal_{n}")));
                low.extend(space.low.iter().copied());
                high.extend(space.high.iter().copied());
            }
            inputs.extend((0..count).map(|g| format!("goal_{g}")));
            low.extend(vec![0.0; count]);
            high.extend(vec![1.0; count]);
            let controller =
                Dqn::with_inputs(config.init.dqn_params(&config.dqn), &inputs, &low, &high, names.len(), &mut init);
            Ok(GoalController::for_each_goal(controller, positions, space.names.len(), &config.hdqn)
                .into_iter()
                .map(|g| Box::new(g) as Box<dyn OptionLearner>)
                .collect())
        }
        ActionSpace::Discrete(names) => {
            let mut learners: Vec<Dqn> = (0..count)
                .map(|_| Dqn::new(config.init.dqn_params(&config.dqn), &space, names.len(), &mut init))
                .collect();
            if let Some(amdp) = amdp {
                let amdp = Arc::new(amdp.clone());
                for (o, dqn) in learners.iter_mut().enumerate() {
                    let amdp = Arc::clone(&amdp);
                    dqn.set_return_bound(Box::new(move |obs| amdp.options[o].return_bound(&amdp, obs)));
                }
            }
            // Read on every start, resume included: the demonstrations are not checkpointed.
            if let (Some(folder), true) = (&config.demos, with_demos) {
                let files = demos::demo_files(&config.run_dir.join("config.toml"), folder)?;
                let read = crate::demo::read_all(&files)?;
                match amdp {
                    Some(amdp) => {
                        let experiences = demos::option_experiences(&read, amdp, env, config.room.actions)?;
                        for (dqn, e) in learners.iter_mut().zip(experiences) {
                            dqn.add_demonstrations(e);
                        }
                    }
                    // DQfD: the flat learner keeps every demo step.
                    None => learners[0].add_demonstrations(demos::flat_experiences(
                        &read,
                        env,
                        config.simulator(),
                        config.room.actions,
                    )?),
                }
                // After every network is made, from the same stream (nothing drawn without it).
                for dqn in &mut learners {
                    dqn.pretrain(&mut init);
                }
            }
            Ok(learners.into_iter().map(|l| Box::new(l) as Box<dyn OptionLearner>).collect())
        }
        ActionSpace::Continuous { dim, low, high } => {
            let targets = egocentric_targets(config, env, &space, amdp, count)?;
            let mut inputs: Vec<String> = space.names.iter().map(|n| n.to_string()).collect();
            if targets.iter().any(Option::is_some) {
                inputs.extend(egocentric::INPUTS.iter().map(|n| n.to_string()));
            }
            let mut learners: Vec<PpoOption> = targets
                .into_iter()
                .map(|target| {
                    let ppo = Ppo::new(config.ppo.clone(), inputs.len(), dim, &mut init);
                    PpoOption { ppo, inputs: inputs.clone(), low, high, target }
                })
                .collect();
            // Behaviour cloning of the demos' pieces (of the whole demos for the flat agent),
            // from the seed's third stream. On resume it is redone and then overwritten.
            if let (Some(folder), true) = (&config.demos, with_demos) {
                let files = demos::demo_files(&config.run_dir.join("config.toml"), folder)?;
                let read = crate::demo::read_all(&files)?;
                let pairs = match amdp {
                    Some(amdp) => demos::option_action_pairs(&read, amdp, env)?,
                    None => vec![demos::flat_action_pairs(&read, env)?],
                };
                let mut shuffle = ChaCha8Rng::seed_from_u64(config.seed);
                shuffle.set_stream(2);
                for (learner, p) in learners.iter_mut().zip(&pairs) {
                    let observations: Cow<[Vec<f64>]> = match &learner.target {
                        Some(t) => p.observations.iter().map(|o| t.extend(o)).collect(),
                        None => Cow::Borrowed(&p.observations),
                    };
                    learner.ppo.clone_behaviour(&observations, &p.actions, &mut shuffle);
                    if config.ppo.demo_loss_weight > 0.0 {
                        learner.ppo.keep_demonstrations(&observations, &p.actions);
                    }
                }
            }
            Ok(learners.into_iter().map(|l| Box::new(l) as Box<dyn OptionLearner>).collect())
        }
    }
}

/// Each PPO learner's target in the robot's frame when `[ppo] egocentric_target` asks for it:
/// its option's subgoal, or the flat agent's goal; `None` each otherwise.
fn egocentric_targets(
    config: &TrainConfig,
    env: &dyn Env,
    space: &ObservationSpace,
    amdp: Option<&AbstractMdp>,
    count: usize,
) -> Result<Vec<Option<EgocentricTarget>>> {
    if !config.ppo.egocentric_target {
        return Ok(vec![None; count]);
    }
    let names = space.names;
    let planar = |features: &[&str], center: &[f64]| -> Option<EgocentricTarget> {
        if features != ["x", "y"] {
            return None;
        }
        EgocentricTarget::new(space, [center[0], center[1]])
    };
    let refuse = |what: String| Error::Parameter {
        name: "ppo.egocentric_target".into(),
        message: format!("needs targets in x, y and a torso quaternion (qw, qx, qy, qz): {what}"),
    };
    match amdp {
        Some(amdp) => amdp
            .options
            .iter()
            .map(|o| {
                let features: Vec<&str> = amdp.binding.observation_index[o.factor].iter().map(|&i| names[i]).collect();
                planar(&features, &o.target)
                    .map(Some)
                    .ok_or_else(|| refuse(format!("option {} is over {features:?}", o.id)))
            })
            .collect(),
        None => {
            let [goal] = &env.goal_regions()[..] else {
                return Err(refuse("this simulator has no single goal region".into()));
            };
            Ok(vec![Some(
                planar(goal.features, &goal.center)
                    .ok_or_else(|| refuse(format!("the goal is over {:?}", goal.features)))?,
            )])
        }
    }
}

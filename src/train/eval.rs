//! `hsg eval`: greedy (small-epsilon) episodes of a trained run, summarised in eval.json.

use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::{MetaKind, TrainConfig};
use crate::agent::dqn::Dqn;
use crate::agent::meta::{FixedController, QEntry, QTable};
use crate::env::room::Room;
use crate::env::{Action, ActionSpace, Env};
use crate::error::{Error, Result};
use crate::io::read_json;

/// What eval.json holds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    /// Episodes played.
    pub episodes: usize,
    /// Mean extrinsic return.
    pub mean_return: f64,
    /// Standard error of the mean return.
    pub stderr_return: f64,
    /// Fraction of episodes that opened a door.
    pub success_rate: f64,
    /// Mean episode length.
    pub mean_length: f64,
    /// Per subgoal id, the fraction of episodes that reached it.
    pub subgoal_reached: std::collections::BTreeMap<String, f64>,
}

/// How the evaluated policies explore.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Exploration {
    /// Every learner acts epsilon-greedily with this epsilon.
    Epsilon(f64),
    /// Each learner with its epsilon at the end of training (from options/steps.json): what
    /// the last training episodes saw, for telling a weak greedy policy from a broken run.
    AsTrained,
}

/// Which of a run's networks play.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Networks {
    /// The networks the run ended with (options/ID.safetensors).
    Final,
    /// Each option's best network by its recent success rate in training
    /// (options/best/ID.safetensors, see [`super::best`]); the final one where it has none.
    Best,
}

/// Plays `episodes` episodes of the run in `run_dir` with `networks`, exploring as
/// `exploration` says.
pub fn evaluate(
    run_dir: &Path,
    episodes: usize,
    seed: u64,
    exploration: Exploration,
    networks: Networks,
) -> Result<Evaluation> {
    let config = TrainConfig::read_run(&run_dir.join("config.toml"))?;
    let steps_path = run_dir.join("options").join("steps.json");
    let own_steps: Option<std::collections::BTreeMap<String, u64>> = match exploration {
        Exploration::Epsilon(_) => None,
        Exploration::AsTrained => Some(read_json(&steps_path)?),
    };
    let epsilon_of = |name: &str| -> Result<f64> {
        match (exploration, &own_steps) {
            (Exploration::Epsilon(e), _) => Ok(e),
            (Exploration::AsTrained, Some(steps)) => {
                let own = steps
                    .get(name)
                    .ok_or_else(|| Error::malformed(&steps_path, name, "no step count for this learner"))?;
                Ok(config.dqn.epsilon(*own))
            }
            (Exploration::AsTrained, None) => unreachable!("steps.json is read for AsTrained"),
        }
    };
    let mut env = Room::new(config.room.clone());
    let space = env.observation_space();
    let ActionSpace::Discrete(names) = env.action_space() else { unreachable!("the room is discrete") };
    // Initial weights only until the run's are loaded.
    let mut init = ChaCha8Rng::seed_from_u64(seed);
    let mut fresh = || -> Result<Dqn> { Ok(Dqn::new(config.dqn.clone(), &space, names.len(), &mut init)) };
    let load = |dqn: &mut Dqn, path: &Path| dqn.load(path);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut returns = Vec::with_capacity(episodes);
    let (mut successes, mut lengths) = (0usize, 0usize);
    let mut reached: std::collections::BTreeMap<String, usize> = std::collections::BTreeMap::new();
    if config.meta == MetaKind::Flat {
        let mut dqn = fresh()?;
        load(&mut dqn, &run_dir.join("options/flat.safetensors"))?;
        let epsilon = epsilon_of("flat")?;
        for e in 0..episodes {
            env.reset(seed.wrapping_add(e as u64));
            let (mut ret, mut len) = (0.0, 0);
            loop {
                let a = dqn.act_with(env.observation(), epsilon, &mut rng);
                let s = env.step(&Action::Discrete(a)).map_err(|e| Error::Failed(e.to_string()))?;
                ret += s.reward;
                len += 1;
                if s.done() {
                    successes += usize::from(ret >= 300.0);
                    break;
                }
            }
            returns.push(ret);
            lengths += len;
        }
    } else {
        let amdp = config.abstract_mdp(&env)?.ok_or_else(|| Error::Usage("the run has no amdp".into()))?;
        let mut options = Vec::new();
        let mut epsilons = Vec::new();
        for o in &amdp.options {
            let name = super::learner_name(o);
            let mut dqn = fresh()?;
            let best = run_dir.join("options").join("best").join(format!("{name}.safetensors"));
            let path = match networks {
                Networks::Best if best.exists() => best,
                _ => run_dir.join("options").join(format!("{name}.safetensors")),
            };
            load(&mut dqn, &path)?;
            options.push(dqn);
            epsilons.push(epsilon_of(&name)?);
        }
        let table = match config.meta {
            MetaKind::Fixed => QTable::new(amdp.options.len()),
            _ => QTable::from_entries(amdp.options.len(), read_json::<Vec<QEntry>>(&run_dir.join("meta.json"))?),
        };
        let mut fixed = FixedController::from_amdp(&amdp);
        for e in 0..episodes {
            env.reset(seed.wrapping_add(e as u64));
            fixed.restart();
            let life = super::LifeWatch::new(&env, env.observation());
            let mut state = amdp.next_state(&amdp.start, env.observation());
            let (mut ret, mut len, mut over) = (0.0, 0usize, false);
            let mut seen = std::collections::BTreeSet::new();
            while !over {
                let allowed = amdp.allowed(&state);
                // As in training: after the sequence, its last option acts on.
                fixed.skip_held(&state);
                let finishing = config.meta == MetaKind::Fixed && fixed.done();
                let choice = match config.meta {
                    MetaKind::Fixed if finishing => fixed.finisher(),
                    MetaKind::Fixed => fixed.choose(&allowed),
                    _ => table.greedy_random_ties(&state, &allowed, &mut rng),
                };
                let Some(o) = choice else { break };
                let mut k = 0;
                let done_option = loop {
                    let before = env.observation().to_vec();
                    let a = options[o].act_with(&before, epsilons[o], &mut rng);
                    let s = env.step(&Action::Discrete(a)).map_err(|e| Error::Failed(e.to_string()))?;
                    ret += s.reward;
                    len += 1;
                    k += 1;
                    state = amdp.next_state(&state, env.observation());
                    let lost = life.lost(&before, env.observation());
                    for p in &amdp.options {
                        if p.reached(&amdp, env.observation()) {
                            seen.insert(p.id.clone());
                        }
                    }
                    if s.done() {
                        over = true;
                    }
                    if lost && !s.done() {
                        let (waited, ended) = life.wait_out(&mut env)?;
                        len += waited as usize;
                        over |= ended;
                        state = life.respawned(&amdp, &state, env.observation());
                        fixed.resync(&state);
                    }
                    let hit = !finishing && amdp.options[o].reached(&amdp, env.observation());
                    if hit || lost || s.done() || k >= config.option_timeout {
                        break hit;
                    }
                };
                fixed.finished(done_option);
            }
            successes += usize::from(ret >= 300.0);
            returns.push(ret);
            lengths += len;
            for id in seen {
                *reached.entry(id).or_insert(0usize) += 1;
            }
        }
    }
    let n = returns.len().max(1) as f64;
    let mean = returns.iter().sum::<f64>() / n;
    let var = returns.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    Ok(Evaluation {
        episodes: returns.len(),
        mean_return: mean,
        stderr_return: (var / n).sqrt(),
        success_rate: successes as f64 / n,
        mean_length: lengths as f64 / n,
        subgoal_reached: reached.into_iter().map(|(id, c)| (id, c as f64 / n)).collect(),
    })
}

//! The demonstrations as experience for the options (config `demos`, used with
//! `[dqn] demo_fraction`).
//!
//! Each demonstration is cut where it reaches a subgoal, exactly as experience sharing cuts the
//! agent's own steps: the steps since the previous subgoal become experiences of every option
//! whose subgoal the last step reached, with that option's intrinsic reward, done on the last
//! step. The transitions come from the CSV rows themselves (the observation before each action
//! and the next row's), so no simulator seed has to match. An option that is rarely run to
//! success (the door, reached from the respawn point after a jump over a fatal gap) otherwise
//! hardly ever sees its subgoal; with them every minibatch can hold a few steps that do.

use std::path::{Path, PathBuf};

use crate::agent::replay::{Experience, SharedSegment};
use crate::amdp::AbstractMdp;
use crate::demo::Demonstration;
use crate::env::Env;
use crate::error::{Error, Result};

/// The CSV files of the `demos` folder, sorted by name.
pub fn demo_files(config: &Path, folder: &Path) -> Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(folder)
        .map_err(|e| Error::malformed(config, "demos", format!("cannot read the folder {}: {e}", folder.display())))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(Error::malformed(config, "demos", format!("no .csv files in {}", folder.display())));
    }
    Ok(files)
}

/// Per option (in the amdp's order), its experiences from `demos`, whose `action` column holds
/// Atari action numbers, taken as indices of the room's configured action set `actions`. An
/// action the set lacks is an error naming the file and line (it would mean nothing to the
/// learner, or lie outside its network's outputs).
pub fn option_experiences(
    demos: &[Demonstration],
    amdp: &AbstractMdp,
    env: &dyn Env,
    actions: crate::env::room::actions::ActionSet,
) -> Result<Vec<Vec<Experience>>> {
    let mut out = vec![Vec::new(); amdp.options.len()];
    for demo in demos {
        let file = &demo.source.file;
        let columns = env
            .feature_names()
            .iter()
            .map(|name| {
                demo.column_index(name).ok_or_else(|| {
                    Error::malformed(
                        file,
                        "line 1",
                        format!(
                            "no column \"{name}\": training on demonstrations needs every feature of the simulator"
                        ),
                    )
                })
            })
            .collect::<Result<Vec<usize>>>()?;
        let numbers = crate::env::discrete_actions(demo)?;
        let actions = numbers
            .iter()
            .enumerate()
            .map(|(t, &a)| {
                actions.index_of(a).ok_or_else(|| {
                    let name = crate::env::room::actions::ATARI_ACTIONS.get(a).copied().unwrap_or("no Atari action");
                    Error::malformed(
                        file,
                        format!("line {}, column \"action\"", t + 2),
                        format!(
                            "action {a} ({name}) is not in the room's action set ({}: {})",
                            serde_json::to_string(&actions).unwrap_or_default(),
                            actions.names().join(", ")
                        ),
                    )
                })
            })
            .collect::<Result<Vec<usize>>>()?;
        crate::env::every_step(demo, "training on demonstrations")?;
        let observation = |t: usize| -> Vec<f64> { columns.iter().map(|&c| demo.row(t)[c]).collect() };
        let mut segment = SharedSegment::default();
        for (t, &action) in actions.iter().enumerate().take(demo.len().saturating_sub(1)) {
            let (before, after) = (observation(t), observation(t + 1));
            segment.record(&before, action, &after);
            let reached = amdp.newly_reached(&before, &after);
            if !reached.is_empty() {
                segment.share_with(
                    &reached,
                    |o, e| out[o].push(e),
                    |o, b, a| amdp.options[o].intrinsic_reward(amdp, b, a),
                );
            }
        }
    }
    Ok(out)
}

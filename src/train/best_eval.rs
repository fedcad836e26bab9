//! The agent at its best evaluation while training (`eval_every`): the options' networks and
//! the meta-controller's files of that moment, in RUN/best-eval/, for `hsg eval --best-eval`.
//!
//! Why: a run's networks keep changing to its last step, and an evaluation while training
//! that was at 400 for the last million steps can dip at the final one (an option's network
//! of that moment dies where the one before did not), so the final snapshot can understate a
//! run. Keeping the snapshot of the best evaluation (the highest mean return; ties go to the
//! later one, trained longer) is Stable-Baselines3's `EvalCallback(best_model_save_path)`.
//! The evaluations while training play their own episodes ([`super::VALIDATION_SEED`]), not
//! `hsg eval`'s, so a snapshot chosen on them is measured on episodes it was not chosen by.
//! The folder is written beside the old one and swapped in; a resumed run replays the same
//! evaluations and rewrites the same bytes.

use std::path::{Path, PathBuf};

use super::records::EvalPoint;
use super::rollout::Hierarchy;
use crate::agent::learner::OptionLearner;
use crate::error::Result;

/// The snapshot's folder in a run.
pub fn best_eval_dir(run_dir: &Path) -> PathBuf {
    run_dir.join("best-eval")
}

/// True when `point` is at least as good as every evaluation in `before` (the ones before it).
pub fn is_best(before: &[EvalPoint], point: &EvalPoint) -> bool {
    before.iter().all(|e| point.mean_return >= e.mean_return)
}

/// Writes the snapshot of this moment: best-eval/options/NAME.safetensors, the
/// meta-controller's files (meta.json for a table) and best-eval/evaluation.json (`point`).
pub(super) fn write(
    run_dir: &Path,
    hierarchy: Option<&Hierarchy>,
    (names, learners): (&[String], &[Box<dyn OptionLearner>]),
    point: &EvalPoint,
) -> Result<()> {
    crate::io::replace_dir(&best_eval_dir(run_dir), |fresh| {
        super::write_agent(fresh, hierarchy, (names, learners))?;
        crate::io::write_json(&fresh.join("evaluation.json"), point)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(step: u64, mean_return: f64) -> EvalPoint {
        EvalPoint { step, episodes: 20, mean_return, stderr_return: 0.0, success_rate: 0.0, mean_length: 1.0 }
    }

    #[test]
    fn the_highest_return_is_best_and_ties_go_to_the_later_evaluation() {
        assert!(is_best(&[], &point(100, 0.0)), "the first evaluation is the best so far");
        let done = [point(100, 50.0), point(200, 400.0), point(300, 330.0)];
        assert!(!is_best(&done, &point(400, 385.0)));
        assert!(is_best(&done, &point(400, 400.0)), "a tie: the later snapshot");
        assert!(is_best(&done[..1], &point(200, 400.0)));
    }
}

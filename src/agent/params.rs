//! Range checks shared by the learners' hyperparameters and the simulators' settings (linfa
//! style: checked before anything is fitted, the first bad key named), and the learners' one
//! learning-rate schedule.

/// In [0, 1].
pub(crate) fn unit(x: f64) -> bool {
    (0.0..=1.0).contains(&x)
}

/// A finite number > 0.
pub(crate) fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

/// A finite number >= 0.
pub(crate) fn at_least_zero(x: f64) -> bool {
    x.is_finite() && x >= 0.0
}

/// Hidden layer widths: one or more, each > 0.
pub(crate) fn widths(hidden: &[usize]) -> bool {
    !hidden.is_empty() && hidden.iter().all(|&h| h > 0)
}

/// The first check that fails, as `(key, what is wrong)`; `Ok` when all pass.
pub(crate) fn first_failure(checks: &[(&'static str, bool, &str)]) -> Result<(), (&'static str, String)> {
    match checks.iter().find(|(_, ok, _)| !ok) {
        Some((key, _, message)) => Err((key, (*message).to_owned())),
        None => Ok(()),
    }
}

/// A learning rate `start` after `steps` of a learner's own steps, falling linearly to
/// `final_fraction` of it over `decay_steps` and staying there (DQN's and PPO's schedule).
pub(crate) fn decayed_learning_rate(start: f64, final_fraction: f64, decay_steps: u64, steps: u64) -> f64 {
    let f = (steps as f64 / decay_steps as f64).min(1.0);
    start * (1.0 - f * (1.0 - final_fraction))
}

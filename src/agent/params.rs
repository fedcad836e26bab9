//! Range checks shared by the learners' hyperparameters and the simulators' settings (linfa
//! style: checked before anything is fitted, the first bad key named).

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

//! Reward shaping in the maze, beyond the options' distance reward and the fall's penalty.
//!
//! - [`toward_goal`] (`flat_shaping`): the flat agent's potential-based shaping toward the goal
//!   (Ng, Harada and Russell 1999: `gamma phi(s') - phi(s)` with `phi = -scale x distance`,
//!   `phi` of a terminal state 0), the "potential-based reward" the paper says flat learners
//!   fail with.
//! - [`tilt_cost`] (`tilt_penalty`): every PPO learner pays for each step its torso leans past
//!   [`FREE_TILT_DEGREES`]. The ant's falls come after it tilts for 20-30 steps, and the fall's
//!   penalty reaches those steps only through GAE, which weighs it below a third twenty steps
//!   back; most tilts do not end in a fall at all and teach nothing without a cost of their own.
//!   (A potential-based version would change nothing an exact critic sees: the critic learns
//!   `V - phi` and the advantages are the same.)

use crate::env::antmaze::{maze, tilt_degrees};
use crate::train::TrainConfig;

/// The tilt that costs nothing (degrees): the demonstrations' gait leans at most 9.6 degrees.
pub const FREE_TILT_DEGREES: f64 = 15.0;

/// The flat agent's shaping toward the maze's goal (`flat_shaping`).
pub(crate) fn toward_goal(config: &TrainConfig, before: &[f64], after: &[f64], terminal: bool) -> f64 {
    if config.flat_shaping == 0.0 {
        return 0.0;
    }
    let (gx, gy) = maze::GOAL;
    let phi = |o: &[f64]| -config.flat_shaping * (o[0] - gx).hypot(o[1] - gy);
    let after = if terminal { 0.0 } else { config.ppo.gamma * phi(after) };
    after - phi(before)
}

/// The cost of a step that ends in `after` (`tilt_penalty`): `tilt_penalty` times the tilt past
/// [`FREE_TILT_DEGREES`] as a fraction of the rest of the way to `antmaze.max_tilt_degrees` (a
/// fall; 90 by default), so a step at the fall's tilt costs `tilt_penalty`; subtracted from the
/// learner's reward.
pub(crate) fn tilt_cost(config: &TrainConfig, after: &[f64]) -> f64 {
    if config.tilt_penalty == 0.0 {
        return 0.0;
    }
    let tilt = tilt_degrees(after);
    let fall = config.antmaze.max_tilt_degrees;
    config.tilt_penalty * ((tilt - FREE_TILT_DEGREES) / (fall - FREE_TILT_DEGREES)).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::antmaze::{uprightness, FEATURES};

    /// An observation whose torso is tilted by `degrees` about the x axis.
    fn tilted(degrees: f64) -> Vec<f64> {
        let mut o = vec![0.0; FEATURES.len()];
        let half = degrees.to_radians() / 2.0;
        (o[3], o[4]) = (half.cos(), half.sin());
        o
    }

    fn config(tilt_penalty: f64) -> TrainConfig {
        let mut config: TrainConfig = toml::from_str(
            "env = \"antmaze\"\nmeta = \"fixed\"\nsteps = 1\nseed = 0\nrun_dir = \"r\"\namdp = \"a.json\"",
        )
        .expect("a minimal config");
        config.tilt_penalty = tilt_penalty;
        config
    }

    #[test]
    fn uprightness_is_the_cosine_of_the_tilt() {
        for degrees in [0.0, 30.0, 90.0, 180.0] {
            assert!((uprightness(&tilted(degrees)) - f64::to_radians(degrees).cos()).abs() < 1e-12);
        }
    }

    /// The gait's lean is free; past it the cost grows linearly to `tilt_penalty` at 90 degrees.
    #[test]
    fn tilt_cost_is_free_within_the_gait_and_linear_past_it() {
        let c = config(5.0);
        assert_eq!(tilt_cost(&c, &tilted(0.0)), 0.0);
        assert_eq!(tilt_cost(&c, &tilted(FREE_TILT_DEGREES - 0.1)), 0.0);
        let at = |d: f64| tilt_cost(&c, &tilted(d));
        assert!((at(90.0) - 5.0).abs() < 1e-9, "{}", at(90.0));
        assert!((at(52.5) - 2.5).abs() < 1e-9, "halfway from 15 to 90 degrees: {}", at(52.5));
        assert!(at(30.0) < at(45.0) && at(45.0) < at(60.0));
        assert_eq!(tilt_cost(&config(0.0), &tilted(80.0)), 0.0, "off");
    }

    /// The cost reaches `tilt_penalty` at the fall's tilt the maze is set to, not at a constant.
    #[test]
    fn tilt_cost_is_full_at_the_configured_fall() {
        let mut c = config(4.0);
        c.antmaze.max_tilt_degrees = 45.0;
        assert!((tilt_cost(&c, &tilted(45.0)) - 4.0).abs() < 1e-9, "{}", tilt_cost(&c, &tilted(45.0)));
        assert!((tilt_cost(&c, &tilted(30.0)) - 2.0).abs() < 1e-9, "halfway from 15 to 45 degrees");
    }

    #[test]
    fn toward_goal_is_zero_at_a_standstill_with_gamma_one_and_refunds_at_the_end() {
        let mut c = config(0.0);
        (c.flat_shaping, c.ppo.gamma) = (2.0, 1.0);
        let mut near = vec![0.0; FEATURES.len()];
        near[0] = maze::GOAL.0 + 1.0;
        let mut far = near.clone();
        far[0] += 3.0;
        assert_eq!(toward_goal(&c, &near, &near, false), 0.0);
        assert!((toward_goal(&c, &far, &near, false) - 6.0).abs() < 1e-12, "3 m closer at scale 2");
        assert!((toward_goal(&c, &near, &near, true) - 2.0).abs() < 1e-12, "phi(terminal) = 0");
    }
}

//! An option's target as the robot sees it: how far ahead and how far to its left, in the
//! torso's own frame (`[ppo] egocentric_target`). Two inputs appended to a PPO option's
//! observation. With the maze's absolute x, y and the torso's quaternion alone a policy must work
//! out the turn toward its subgoal itself; the ant options that learned without these walked
//! past their subgoal's 0.5 m disc a metre to the side and stayed against the wall beyond it.

use crate::env::ObservationSpace;

/// The names of the two appended inputs, in order.
pub const INPUTS: [&str; 2] = ["target_ahead", "target_left"];

/// Where one target lies in the robot's frame; built from the feature names it needs.
#[derive(Debug, Clone, PartialEq)]
pub struct EgocentricTarget {
    target: [f64; 2],
    /// Indices of x, y, qw, qx, qy, qz in the observation.
    index: [usize; 6],
}

impl EgocentricTarget {
    /// For `target` (x, y) in an observation with features x, y and the torso's quaternion
    /// qw, qx, qy, qz; `None` when the observation lacks one of them.
    pub fn new(space: &ObservationSpace, target: [f64; 2]) -> Option<Self> {
        let find = |name: &str| space.names.iter().position(|n| *n == name);
        let index = [find("x")?, find("y")?, find("qw")?, find("qx")?, find("qy")?, find("qz")?];
        Some(EgocentricTarget { target, index })
    }

    /// The target ahead of the torso and to its left (metres), the torso's heading being its
    /// yaw.
    pub fn offset(&self, observation: &[f64]) -> [f64; 2] {
        let [x, y, w, qx, qy, qz] = self.index.map(|i| observation[i]);
        let yaw = (2.0 * (w * qz + qx * qy)).atan2(1.0 - 2.0 * (qy * qy + qz * qz));
        let (dx, dy) = (self.target[0] - x, self.target[1] - y);
        let (sin, cos) = yaw.sin_cos();
        [cos * dx + sin * dy, -sin * dx + cos * dy]
    }

    /// `observation` with the offset appended.
    pub fn extend(&self, observation: &[f64]) -> Vec<f64> {
        let mut extended = Vec::with_capacity(observation.len() + INPUTS.len());
        extended.extend_from_slice(observation);
        extended.extend(self.offset(observation));
        extended
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn space() -> ObservationSpace {
        let names: &'static [&'static str] = &["x", "y", "z", "qw", "qx", "qy", "qz"];
        ObservationSpace { names, low: vec![0.0; 7], high: vec![1.0; 7] }
    }

    /// A torso at (x, y) turned by `yaw` about the vertical.
    fn torso(x: f64, y: f64, yaw: f64) -> Vec<f64> {
        vec![x, y, 0.5, (yaw / 2.0).cos(), 0.0, 0.0, (yaw / 2.0).sin()]
    }

    #[test]
    fn the_target_is_ahead_or_beside_as_the_torso_turns() {
        let t = EgocentricTarget::new(&space(), [0.0, 8.0]).unwrap();
        let close = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9;
        // Facing +x (yaw 0) from the origin, a target up the y axis is to the left.
        assert!(close(t.offset(&torso(0.0, 0.0, 0.0)), [0.0, 8.0]));
        // Turned to face +y it is straight ahead; turned to face -x it is to the right.
        assert!(close(t.offset(&torso(0.0, 0.0, std::f64::consts::FRAC_PI_2)), [8.0, 0.0]));
        assert!(close(t.offset(&torso(0.0, 0.0, std::f64::consts::PI)), [0.0, -8.0]));
        // From (2, 8) facing +x the target is 2 m behind.
        assert!(close(t.offset(&torso(2.0, 8.0, 0.0)), [-2.0, 0.0]));
        assert_eq!(t.extend(&torso(0.0, 0.0, 0.0)).len(), 9);
    }

    #[test]
    fn an_observation_without_a_quaternion_has_no_frame() {
        let names: &'static [&'static str] = &["x", "y"];
        assert!(EgocentricTarget::new(&ObservationSpace { names, low: vec![0.0; 2], high: vec![1.0; 2] }, [0.0, 0.0])
            .is_none());
    }
}

//! `antmaze`: MuJoCo's ant walking through a U-shaped maze, on rapier3d physics.
//!
//! - **Robot** ([`ant`]): ant.xml's torso, legs, joint ranges, density and friction; eight
//!   position motors. Physics step 0.01 s, 5 physics steps per control step (20 Hz).
//! - **Maze** ([`maze`]): start bottom right at (0, 0), goal bottom left at (-8, 0), 4 m cells.
//! - **Reward**: 1 when the torso comes within 0.5 m of the goal point, which ends the episode
//!   (`terminated`). A fall also ends it (`terminate_when_unhealthy`, on by default): the torso
//!   lower than 0.26 m (on the ground: its radius is 0.25) or tilted past 90 degrees (on its side
//!   or back). That is Roboschool's ant, the paper's simulator (alive while z > 0.26), not gym's
//!   healthy range [0.2, 1.0]: with gym's ceiling every option call that "fell" was a hop of the
//!   torso to 1.00-1.07 m from which the ant lands on its feet (see docs/results.md). The walls are
//!   4 m high (HIRO's maze), so hops cannot clear them. `max_steps` control steps truncate it.
//! - **Actions**: 8 values in [-1, 1], in ant.xml's motor order (hip 1, ankle 1, ..., hip 4,
//!   ankle 4), each setting its joint's target across the joint's range: hips -30..30 degrees
//!   (positive turns the leg counter-clockwise seen from above), ankles 30..70 degrees below level
//!   (positive bends the shin further down).
//! - **Observation** ([`FEATURES`], 33 values): D4RL's 29 (torso position x, y, z; orientation
//!   quaternion w, x, y, z; 8 joint angles; torso linear and angular velocity; 8 joint
//!   velocities), then 4 foot contacts (1 while the shin touches the ground or a wall).
//!   Legs: 1 front left (+x, +y), 2 front right (-x, +y), 3 back (-x, -y), 4 right back (+x, -y),
//!   as ant.xml names them; the torso's own +x is between legs 1 and 4.
//! - **Reset**: the torso starts at the start facing up the first corridor (+y), its position
//!   and heading perturbed by the episode's seed (uniform +-0.1 m, +-0.1 rad), standing on its
//!   feet; one physics step at rest follows so that the first observation has its contacts.
//! - Same seed and actions give the same trajectory to the last bit (one process, one build).

pub mod ant;
pub mod expert;
pub mod maze;
pub mod render;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

use crate::env::{Action, ActionSpace, Env, Frame, GoalRegion, InvalidAction, ObservationSpace, Step};
use ant::{AntBody, ANKLE_MID};

/// Observation features, in order.
pub const FEATURES: [&str; 33] = [
    "x",
    "y",
    "z",
    "qw",
    "qx",
    "qy",
    "qz",
    "hip_1",
    "ankle_1",
    "hip_2",
    "ankle_2",
    "hip_3",
    "ankle_3",
    "hip_4",
    "ankle_4",
    "vx",
    "vy",
    "vz",
    "wx",
    "wy",
    "wz",
    "hip_1_vel",
    "ankle_1_vel",
    "hip_2_vel",
    "ankle_2_vel",
    "hip_3_vel",
    "ankle_3_vel",
    "hip_4_vel",
    "ankle_4_vel",
    "foot_1_contact",
    "foot_2_contact",
    "foot_3_contact",
    "foot_4_contact",
];

/// Index of the first joint angle in the observation.
const JOINTS_AT: usize = 7;
/// Index of the first joint velocity.
const JOINT_VELS_AT: usize = 21;
/// Index of the first foot contact.
const CONTACTS_AT: usize = 29;
/// Physics step in seconds.
pub const PHYSICS_DT: f32 = 0.01;
/// Physics steps per control step.
pub const FRAME_SKIP: usize = 5;
/// The torso's heading at the start: up the first corridor.
pub const START_YAW: f64 = std::f64::consts::FRAC_PI_2;

/// Settings of the maze task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AntMazeConfig {
    /// Control steps after which an episode is truncated.
    pub max_steps: u64,
    /// Healthy torso heights (z), inclusive. The default has no ceiling (`inf`); gym's Ant-v5
    /// uses [0.2, 1.0].
    pub healthy_z: (f64, f64),
    /// The torso counts as fallen past this tilt from upright (degrees).
    pub max_tilt_degrees: f64,
    /// End the episode when the ant falls (leaves the healthy height range or tilts too far).
    pub terminate_when_unhealthy: bool,
    /// Velocity solver iterations per physics step (rapier's default is 4). The joints' servos
    /// are implicit springs, not constraints, so one iteration (contacts only) stands still
    /// and walks the expert's gait; more cost about 0.3 ms per control step each.
    pub solver_iterations: usize,
    /// Half-width of the uniform start position and heading perturbation (m, rad).
    pub reset_noise: f64,
}

impl Default for AntMazeConfig {
    fn default() -> Self {
        AntMazeConfig {
            max_steps: 3000,
            healthy_z: (0.26, f64::INFINITY),
            max_tilt_degrees: 90.0,
            terminate_when_unhealthy: true,
            solver_iterations: 1,
            reset_noise: 0.1,
        }
    }
}

impl AntMazeConfig {
    /// Checks the settings before a maze is made: `Err((key, what is wrong))` names the first
    /// bad one. Without it a `max_steps` of 0 or no solver iteration trains on nothing, silently.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        use crate::agent::params::{at_least_zero, first_failure};
        let (low, high) = self.healthy_z;
        first_failure(&[
            ("max_steps", self.max_steps > 0, "must be at least 1"),
            (
                "healthy_z",
                low.is_finite() && !high.is_nan() && low < high,
                "must be [low, high] with a finite low below high (high may be inf)",
            ),
            ("max_tilt_degrees", self.max_tilt_degrees > 0.0 && self.max_tilt_degrees <= 180.0, "must lie in (0, 180]"),
            ("solver_iterations", (1..=64).contains(&self.solver_iterations), "must lie in 1..=64"),
            ("reset_noise", at_least_zero(self.reset_noise), "must be a number >= 0"),
        ])
    }
}

/// How upright an observation's torso stands: the z component of its own z axis, from the
/// orientation quaternion (w, x, y, z) at features 3-6; 1 upright, 0 on its side, -1 on its back.
pub fn uprightness(observation: &[f64]) -> f64 {
    let [x, y] = [observation[4], observation[5]];
    (1.0 - 2.0 * (x * x + y * y)).clamp(-1.0, 1.0)
}

/// An observation's torso tilt from upright (degrees): the angle between its own z axis and the
/// world's.
pub fn tilt_degrees(observation: &[f64]) -> f64 {
    uprightness(observation).acos().to_degrees()
}

/// The ant in the maze.
pub struct AntMaze {
    config: AntMazeConfig,
    world: PhysicsWorld,
    ant: AntBody,
    observation: Vec<f64>,
    steps: u64,
    done: bool,
}

impl AntMaze {
    /// A maze with `config`, reset with seed 0.
    pub fn new(config: AntMazeConfig) -> Self {
        let (world, ant) = Self::build(&config, 0);
        let mut env = AntMaze { config, world, ant, observation: vec![0.0; FEATURES.len()], steps: 0, done: false };
        env.observe();
        env
    }

    /// The settings.
    pub fn config(&self) -> &AntMazeConfig {
        &self.config
    }

    /// Control steps taken in this episode.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The physics world (for rendering and tests).
    pub fn world(&self) -> &PhysicsWorld {
        &self.world
    }

    /// The ant's handles in [`Self::world`].
    pub fn ant(&self) -> &AntBody {
        &self.ant
    }

    fn build(config: &AntMazeConfig, seed: u64) -> (PhysicsWorld, AntBody) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut noise =
            || if config.reset_noise > 0.0 { rng.gen_range(-config.reset_noise..=config.reset_noise) } else { 0.0 };
        let (dx, dy, dyaw) = (noise(), noise(), noise());
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -9.81);
        world.integration_parameters.dt = PHYSICS_DT;
        world.integration_parameters.num_solver_iterations = config.solver_iterations.max(1);
        maze::add_maze(&mut world);
        let ant = ant::add_ant(
            &mut world,
            (maze::START.0 + dx) as f32,
            (maze::START.1 + dy) as f32,
            (START_YAW + dyaw) as f32,
        );
        // One physics step at rest, so that the first observation's foot contacts are known
        // (`detect_collisions` alone leaves the bodies frozen in rapier 0.36.1).
        world.step();
        (world, ant)
    }

    fn observe(&mut self) {
        let o = &mut self.observation;
        let torso = &self.world.bodies[self.ant.torso];
        let p = torso.translation();
        let q = torso.rotation();
        let v = torso.linvel();
        let w = torso.angvel();
        o[..7].copy_from_slice(&[p.x, p.y, p.z, q.w, q.x, q.y, q.z].map(f64::from));
        o[15..21].copy_from_slice(&[v.x, v.y, v.z, w.x, w.y, w.z].map(f64::from));
        for j in 0..8 {
            let (angle, velocity) = self.ant.joint_state(&self.world, j);
            let angle = if j % 2 == 1 { angle + ANKLE_MID } else { angle };
            o[JOINTS_AT + j] = f64::from(angle);
            o[JOINT_VELS_AT + j] = f64::from(velocity);
        }
        for (leg, &foot) in self.ant.feet.iter().enumerate() {
            let touching = self.world.narrow_phase.contact_pairs_with(foot).any(|pair| pair.has_any_active_contact());
            o[CONTACTS_AT + leg] = f64::from(u8::from(touching));
        }
    }

    /// The torso's (x, y).
    pub fn position(&self) -> (f64, f64) {
        (self.observation[0], self.observation[1])
    }

    /// The torso's heading about z (radians), from its orientation quaternion.
    pub fn yaw(&self) -> f64 {
        let [w, x, y, z] = [self.observation[3], self.observation[4], self.observation[5], self.observation[6]];
        (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
    }

    /// Distance from the torso to the goal point.
    pub fn distance_to_goal(&self) -> f64 {
        let (x, y) = self.position();
        (x - maze::GOAL.0).hypot(y - maze::GOAL.1)
    }

    /// The torso's tilt from upright (degrees), as [`tilt_degrees`] reads it off the observation.
    pub fn tilt_degrees(&self) -> f64 {
        tilt_degrees(&self.observation)
    }

    /// True while the torso height is in the healthy range and its tilt within the limit.
    pub fn healthy(&self) -> bool {
        let z = self.observation[2];
        self.config.healthy_z.0 <= z
            && z <= self.config.healthy_z.1
            && self.tilt_degrees() <= self.config.max_tilt_degrees
    }
}

impl Env for AntMaze {
    fn feature_names(&self) -> &'static [&'static str] {
        &FEATURES
    }

    fn observation_space(&self) -> ObservationSpace {
        let [x0, y0, x1, y1] = maze::bounds();
        let mut low = vec![-10.0; FEATURES.len()];
        let mut high = vec![10.0; FEATURES.len()];
        (low[0], high[0], low[1], high[1], low[2], high[2]) = (x0, x1, y0, y1, 0.0, maze::WALL_HEIGHT);
        for i in 3..7 {
            (low[i], high[i]) = (-1.0, 1.0);
        }
        for j in 0..8 {
            let (mid, half) = if j % 2 == 0 { (0.0, ant::HIP_RANGE) } else { (ANKLE_MID, ant::ANKLE_RANGE) };
            // A little slack: limits are enforced by the solver, not exactly.
            (low[JOINTS_AT + j], high[JOINTS_AT + j]) = (f64::from(mid - 1.5 * half), f64::from(mid + 1.5 * half));
        }
        for i in CONTACTS_AT..FEATURES.len() {
            (low[i], high[i]) = (0.0, 1.0);
        }
        ObservationSpace { names: &FEATURES, low, high }
    }

    fn action_space(&self) -> ActionSpace {
        ActionSpace::Continuous { dim: 8, low: -1.0, high: 1.0 }
    }

    fn reset(&mut self, seed: u64) {
        (self.world, self.ant) = Self::build(&self.config, seed);
        self.steps = 0;
        self.done = false;
        self.observe();
    }

    fn step(&mut self, action: &Action) -> Result<Step, InvalidAction> {
        let space = self.action_space();
        if !space.contains(action) {
            return Err(InvalidAction { action: action.clone(), space });
        }
        let Action::Continuous(values) = action else { unreachable!("checked above") };
        for (j, &a) in values.iter().enumerate() {
            self.ant.set_target(&mut self.world, j, a as f32 * AntBody::half_range(j));
        }
        for _ in 0..FRAME_SKIP {
            self.world.step();
        }
        self.steps += 1;
        self.observe();
        let mut step = Step { reward: 0.0, terminated: false, truncated: false };
        if self.distance_to_goal() < maze::GOAL_RADIUS {
            step.reward = 1.0;
            step.terminated = true;
        } else if self.config.terminate_when_unhealthy && !self.healthy() {
            step.terminated = true;
        }
        if !step.terminated && self.steps >= self.config.max_steps {
            step.truncated = true;
        }
        self.done = step.done();
        Ok(step)
    }

    fn observation(&self) -> &[f64] {
        &self.observation
    }

    fn render(&self) -> Frame {
        render::robot_view(self, 320, 240).into_frame()
    }

    fn goal_regions(&self) -> Vec<GoalRegion> {
        vec![GoalRegion { features: &["x", "y"], center: vec![maze::GOAL.0, maze::GOAL.1], radius: maze::GOAL_RADIUS }]
    }

    fn is_success(&self, step: &Step) -> bool {
        // Only reaching the goal pays.
        step.reward > 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each bad setting is named; the defaults pass.
    #[test]
    fn check_names_the_first_bad_setting() {
        assert_eq!(AntMazeConfig::default().check(), Ok(()));
        let bad = |config: AntMazeConfig| config.check().expect_err("a bad setting").0;
        let d = AntMazeConfig::default;
        assert_eq!(bad(AntMazeConfig { max_steps: 0, ..d() }), "max_steps");
        assert_eq!(bad(AntMazeConfig { healthy_z: (0.5, 0.2), ..d() }), "healthy_z");
        assert_eq!(bad(AntMazeConfig { healthy_z: (f64::NAN, 1.0), ..d() }), "healthy_z");
        assert_eq!(bad(AntMazeConfig { max_tilt_degrees: -1.0, ..d() }), "max_tilt_degrees");
        assert_eq!(bad(AntMazeConfig { max_tilt_degrees: f64::NAN, ..d() }), "max_tilt_degrees");
        assert_eq!(bad(AntMazeConfig { solver_iterations: 0, ..d() }), "solver_iterations");
        assert_eq!(bad(AntMazeConfig { reset_noise: f64::NAN, ..d() }), "reset_noise");
        assert_eq!(bad(AntMazeConfig { reset_noise: -0.1, ..d() }), "reset_noise");
    }
}

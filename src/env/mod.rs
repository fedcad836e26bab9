//! Simulators: the environment interface every simulator implements, with Gymnasium semantics.
//!
//! `reset(seed)` starts an episode; `step(action)` advances it and reports the reward and
//! whether the episode `terminated` (the task ended: success, death with no lives left) or was
//! `truncated` (a step limit). The observation is a vector of named features (`feature_names`),
//! the same names demonstration CSVs use as columns. Simulators: [`room`] (Montezuma's Revenge's
//! first room), [`antmaze`] (an ant robot in a U-shaped maze, rapier3d physics) and, with cargo
//! feature `ale`, [`ale`] (the real game), and [`chain`] (h-DQN's six-state decision process, its
//! baseline's smallest task), each named by a [`Simulator`], which makes them.

pub mod ale;
pub mod antmaze;
pub mod chain;
mod replay;
pub mod room;
mod simulator;

pub use replay::{action_columns, discrete_actions, every_step, push_step, recorded_actions, replay, step_columns};
pub use simulator::{Simulator, SimulatorSettings};

use std::fmt;

/// An action: an index into a discrete action set, or a vector of continuous values.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// The index of a discrete action.
    Discrete(usize),
    /// Continuous values, one per action dimension.
    Continuous(Vec<f64>),
}

/// The set of valid actions.
#[derive(Debug, Clone, PartialEq)]
pub enum ActionSpace {
    /// `n` actions, `0..n`, with their names.
    Discrete(Vec<&'static str>),
    /// `dim` values, each in `[low, high]`.
    Continuous {
        /// Number of values.
        dim: usize,
        /// Lower bound of each value.
        low: f64,
        /// Upper bound of each value.
        high: f64,
    },
}

impl ActionSpace {
    /// Checks that `action` belongs to this space.
    pub fn contains(&self, action: &Action) -> bool {
        match (self, action) {
            (ActionSpace::Discrete(names), Action::Discrete(a)) => *a < names.len(),
            (ActionSpace::Continuous { dim, low, high }, Action::Continuous(v)) => {
                v.len() == *dim && v.iter().all(|x| x.is_finite() && *low <= *x && *x <= *high)
            }
            _ => false,
        }
    }
}

/// The range of each observation feature (Gymnasium's `Box`), in feature order.
#[derive(Debug, Clone, PartialEq)]
pub struct ObservationSpace {
    /// Feature names.
    pub names: &'static [&'static str],
    /// Lowest value of each feature.
    pub low: Vec<f64>,
    /// Highest value of each feature.
    pub high: Vec<f64>,
}

impl ObservationSpace {
    /// True when every value of `observation` lies in its feature's range.
    pub fn contains(&self, observation: &[f64]) -> bool {
        observation.len() == self.names.len()
            && observation.iter().zip(self.low.iter().zip(&self.high)).all(|(v, (lo, hi))| lo <= v && v <= hi)
    }
}

/// What one step did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// Reward of the step.
    pub reward: f64,
    /// The episode ended (task done, or no lives left).
    pub terminated: bool,
    /// The episode was cut short (step limit).
    pub truncated: bool,
}

impl Step {
    /// True when the episode is over either way.
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// An RGB image, row-major from the top-left, 3 bytes per pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width * height * 3` bytes.
    pub rgb: Vec<u8>,
}

/// Why an action was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}", describe_invalid(.action, .space))]
pub struct InvalidAction {
    /// The action.
    pub action: Action,
    /// The space it is not in.
    pub space: ActionSpace,
}

fn describe_invalid(action: &Action, space: &ActionSpace) -> String {
    match space {
        ActionSpace::Discrete(names) => {
            format!("action {action} is not one of the {} actions 0..={}", names.len(), names.len().saturating_sub(1))
        }
        ActionSpace::Continuous { dim, low, high } => {
            format!("action {action} is not {dim} values in [{low}, {high}]")
        }
    }
}

/// A ball in some features where a task is solved, or finished by the step that enters it:
/// within `radius` of `center` (strictly, as an option's reach is measured).
#[derive(Debug, Clone, PartialEq)]
pub struct GoalRegion {
    /// The features, by name.
    pub features: &'static [&'static str],
    /// The centre, one value per feature.
    pub center: Vec<f64>,
    /// The radius.
    pub radius: f64,
}

/// A simulator.
pub trait Env {
    /// Names of the observation features, in order.
    fn feature_names(&self) -> &'static [&'static str];
    /// The range of each observation feature.
    fn observation_space(&self) -> ObservationSpace;
    /// The valid actions.
    fn action_space(&self) -> ActionSpace;
    /// Starts a new episode; `seed` fixes every random choice of the episode.
    fn reset(&mut self, seed: u64);
    /// Advances one step.
    fn step(&mut self, action: &Action) -> Result<Step, InvalidAction>;
    /// The current observation, one value per feature.
    fn observation(&self) -> &[f64];
    /// A picture of the current state.
    fn render(&self) -> Frame;
    /// Where the task is solved, as regions of some features: the maze's goal disc; the room's
    /// and the game's two doors (the positions that touch one, which opens it with the key).
    /// Empty for tasks solved otherwise. What `hsg build` moves the demos' last subgoals onto
    /// ([`crate::amdp::BuildParams::goal_snap`]).
    fn goal_regions(&self) -> Vec<GoalRegion> {
        Vec::new()
    }
    /// Where an agent passing through `point` (the values of `features`, a subgoal's) in a jump
    /// stands before and after it: for the room and the game, a position in the air over a
    /// floor, no higher above it than a jump rises, is the floor's surface under it. `None` where
    /// the agent can be at `point` without jumping, or the simulator has no floors (the maze).
    /// What `hsg build` moves such a subgoal to ([`crate::amdp::BuildParams::ground_snap`]).
    fn jump_floor(&self, features: &[String], point: &[f64]) -> Option<Vec<f64>> {
        let _ = (features, point);
        None
    }
    /// Whether `step`, just taken, solved the task: what training's and eval's success rates
    /// count (the room: a door opened; the maze: the goal reached).
    fn is_success(&self, step: &Step) -> bool;
    /// Whether `step`, just taken, ended the episode in a failure (the ant's fall): in a
    /// simulator without lives, what an option's call counts as `fell` and pays the death
    /// penalty (h-DQN's critic: its failure reward) for. By default every end that did not
    /// solve the task.
    fn is_failure(&self, step: &Step) -> bool {
        step.terminated && !self.is_success(step)
    }
}

impl fmt::Display for Action {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Action::Discrete(a) => write!(f, "{a}"),
            Action::Continuous(v) => write!(f, "{v:?}"),
        }
    }
}

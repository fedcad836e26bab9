//! Transition State Clustering: subgoals from demonstrations.
//!
//! - [`dpgmm`]: the variational Dirichlet-process Gaussian mixture every clustering step uses;
//! - [`segment`](mod@segment): TSC per factor plus the paper's cross-factor step;
//! - [`subgoals`]: subgoals.json, the stage's output.

pub mod dpgmm;
pub mod dynamics;
mod kmeans;
mod parallel;
pub mod points;
pub mod segment;
mod special;
pub mod subgoals;

pub use dpgmm::{Convergence, DpGmm, DpGmmError, DpGmmParams, Init};
pub use points::Points;
pub use segment::{segment, TscParams};
pub use subgoals::{Subgoal, SubgoalsFile};

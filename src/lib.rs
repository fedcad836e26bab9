//! hsg: hierarchical reinforcement learning from demonstrations.
//!
//! The pipeline, one module per stage, in the order a demonstration goes through it: [`demo`]
//! (demonstrations in and out of CSV), [`features`] (which columns TSC looks at and how they split
//! into factors; `hsg extract`), [`tsc`] (Transition State Clustering: subgoals; `hsg segment`),
//! [`amdp`] (the subgoals as an abstract MDP over a simulator's observation; `hsg build`),
//! [`train`] (a meta-controller and one learner per option trained together in a simulator,
//! checkpoint and resume, eval; `hsg train`, `hsg eval`) and [`report`] (tables, learning curves
//! and pictures; `hsg report`, `hsg render`). Beside them: [`env`](mod@env) (the simulators and
//! their scripted experts; `hsg demos`, `hsg replay`), [`agent`] (the learners: meta-controllers,
//! DQN, PPO and their networks), [`io`], [`progress`] and [`error`]. Every stage the `hsg` binary
//! runs is callable from here; [`cli`] is its command line and [`commands`] its subcommands.
#![warn(missing_docs)]

pub mod agent;
pub mod amdp;
pub mod cli;
pub mod commands;
pub mod demo;
pub mod env;
pub mod error;
pub mod features;
pub mod io;
pub mod progress;
pub mod report;
pub mod train;
pub mod tsc;

pub use error::{Error, Result};

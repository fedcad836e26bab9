//! hsg: hierarchical reinforcement learning from demonstrations.
//!
//! The pipeline, one module per stage: [`demo`] (demonstrations in and out of CSV),
//! [`features`] (feature selection and factors), [`tsc`] (Transition State Clustering: subgoals).
//! Every stage the `hsg` binary runs is callable from here.
#![warn(missing_docs)]

pub mod agent;
pub mod amdp;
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

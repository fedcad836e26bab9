//! Pictures and tables: a small RGB canvas with PNG output, for rendering simulators and
//! trajectories; `hsg report`'s table of runs ([`table`]), learning curves ([`curves`]), and the subgoal
//! map and each evaluated run's greedy route over it ([`map`]).

pub mod canvas;
pub mod curves;
pub mod map;
pub mod table;

pub use canvas::{Canvas, Rgb, PALETTE};

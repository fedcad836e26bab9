//! Pictures and tables: a small RGB canvas with PNG output, for rendering simulators and
//! trajectories; `hsg report`'s table of runs ([`table`]).

pub mod canvas;
pub mod table;

pub use canvas::{Canvas, Rgb, PALETTE};

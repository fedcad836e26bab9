//! Pictures: a small RGB canvas with PNG output, for rendering simulators and trajectories.

pub mod canvas;

pub use canvas::{Canvas, Rgb, PALETTE};

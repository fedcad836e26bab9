//! Progress reporting: the library says what it is doing through [`Progress`]; only the binary
//! draws anything.

/// Receives progress from long-running stages.
pub trait Progress: Sync {
    /// A new stage of the work has begun.
    fn stage(&self, _name: &str) {}
}

/// Reports nothing.
#[derive(Debug, Default, Clone, Copy)]
pub struct Silent;

impl Progress for Silent {}

//! Learners: the meta-controllers over abstract states ([`meta`]) and the option learners'
//! replay memory with the paper's experience sharing ([`replay`]).

#[cfg(feature = "torch")]
pub mod adam;
#[cfg(feature = "torch")]
pub mod dqn;
pub mod meta;
#[cfg(feature = "torch")]
pub mod qnet;
pub mod replay;

//! Learners: the meta-controllers over abstract states ([`meta`]), the option learners'
//! replay memory with the paper's experience sharing ([`replay`]), and (feature `torch`) the
//! option learners themselves: DQN ([`dqn`]), its Q-network ([`qnet`]) and Adam ([`adam`]).

#[cfg(feature = "torch")]
pub mod adam;
#[cfg(feature = "torch")]
pub mod dqn;
pub mod meta;
#[cfg(feature = "torch")]
pub mod qnet;
pub mod replay;

//! Learners: the meta-controllers over abstract states ([`meta`]), the option learners' replay
//! memory with the paper's experience sharing ([`replay`]), and the option learners themselves,
//! behind one trait ([`learner`]): DQN ([`dqn`]) and PPO ([`ppo`]) on plain-Rust networks ([`mlp`], [`adam`]) whose training passes may run on
//! libtorch instead ([`backend`]; cargo feature `torch`), saved as safetensors ([`tensors`]).

pub mod adam;
pub mod backend;
pub mod dqn;
pub mod egocentric;
pub mod hdqn;
pub mod learner;
pub mod meta;
pub mod mlp;
pub(crate) mod params;
pub mod ppo;
pub mod replay;
pub mod tensors;
#[cfg(feature = "torch")]
pub mod torch_mlp;

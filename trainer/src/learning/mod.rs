//! Learning: the MLP and its backpropagation ([`nn`]), PPO ([`ppo`]), the
//! imitation prior's task and reward ([`imitation`]) and the learning-progress
//! curriculum baseline ([`curriculum`]).

pub mod curriculum;
pub mod imitation;
pub mod nn;
pub mod ppo;

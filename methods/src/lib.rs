//! Networks and smoothness methods for PPO, in candle.
//!
//! Small composable values: a [`ParamStore`] owns the named variables (saved as safetensors),
//! networks hold `Var`s from it, and everything random is drawn from the caller's seeded RNG
//! (candle's CPU RNG cannot be seeded).

pub mod activation;
pub mod actor;
pub mod caps;
pub mod dense;
pub mod fast_tanh;
pub mod frozen;
pub mod init;
pub mod jacobian;
pub mod l2c2;
pub mod linear;
pub mod lipsnet;
pub mod liu_lipschitz;
pub mod local_sn;
pub mod method;
pub mod mlp;
pub mod optim;
pub mod params;
pub mod regularizer;

pub use activation::Activation;
pub use actor::ActorMean;
pub use frozen::{Dense, FrozenActor, FrozenMlp};
pub use method::{Architecture, Family, Method, MethodParams, Regularizer};
pub use mlp::Mlp;
pub use optim::Adam;
pub use params::ParamStore;

pub use candle_core::{DType, Device, Result, Tensor, Var};

/// The generator all initialisation and sampling noise comes from.
pub type Rng = rand_chacha::ChaCha8Rng;

//! The neural-network engine: a native f32 multilayer perceptron (optionally with layer
//! normalization after every hidden layer) with a hand-derived backward pass, Adam, gradient
//! clipping, Polyak averaging, policy/value heads, losses and a versioned file format. It is
//! the only code in regulus that knows how a network is computed; agents use three calls —
//! [`Mlp::forward`], [`Mlp::backward`], [`Adam::step`].
//!
//! RL for control trains small networks, where per-call overhead decides the speed, so the
//! engine keeps every parameter of a network in one flat `Vec<f32>` and allocates nothing in
//! forward or backward once its [`Cache`] is sized. Batched matrix products go to the
//! engine's own register-blocked kernels on the widest vectors the processor has, chosen at
//! run time ([`isa()`]: AVX-512, AVX2 + FMA, or plain loops, so one binary runs everywhere),
//! which fuse bias, ReLU and the activation derivative into their stores; a single row, as
//! when acting, goes to row loops. Every path computes each element with the same fused
//! multiply-adds in the same order, and a run's products split over [`parallel`]'s threads
//! only by whole elements, so the same seed gives the same bits on any of them and at any
//! thread count.
//!
//! ```
//! use rand::SeedableRng;
//! use regulus::nn::{Activation, Adam, AdamConfig, Cache, Mlp, MlpSpec};
//!
//! let spec = MlpSpec {
//!     input: 3,
//!     hidden: vec![64, 64],
//!     output: 1,
//!     activation: Activation::Relu,
//!     output_activation: Activation::Identity,
//!     layer_norm: false,
//! };
//! let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(0);
//! let mut net = Mlp::new(spec.clone(), &mut rng);
//! let mut cache = Cache::new(&spec, 32);
//! let mut adam = Adam::new(net.num_params(), AdamConfig::default());
//! let mut grads = vec![0.0; net.num_params()];
//!
//! let x = vec![0.1f32; 32 * 3];
//! let target = vec![1.0f32; 32];
//! let mut dy = vec![0.0; 32];
//! let y = net.forward(&x, 32, &mut cache);
//! let loss = regulus::nn::mse(y, &target, None, &mut dy);
//! grads.fill(0.0); // backward accumulates
//! net.backward(&mut cache, &dy, &mut grads, None);
//! regulus::nn::clip_grad_norm(&mut grads, 10.0);
//! adam.step(net.params_mut(), &grads);
//! assert!(loss > 0.0);
//! ```

mod adam;
mod categorical;
mod error;
pub(crate) mod feature_major;
pub mod flops;
mod heads;
mod init;
mod isa;
mod loss;
pub(crate) mod matmul;
mod mlp;
pub(crate) mod norm;
pub mod parallel;
mod rmsprop;
mod sde;
mod serialize;
mod tanh;
mod update;

pub use adam::{Adam, AdamConfig};
pub use categorical::{
    categorical_backward, categorical_entropy, categorical_log_prob, categorical_log_probs,
    categorical_sample,
};
pub use error::NnError;
pub use heads::{
    diag_gaussian_entropy, diag_gaussian_log_prob, diag_gaussian_log_prob_backward, diag_gaussian_sample,
    dueling_backward, dueling_forward, TanhGaussian, LOG_STD_MAX, LOG_STD_MIN,
};
pub use init::orthogonal_init;
pub use isa::{isa, isa_from_env, parse_isa, Isa, ISA_VAR};
pub use loss::{huber, mse};
pub use mlp::{Activation, Cache, LayerInfo, Mlp, MlpSpec};
pub use rmsprop::{Rmsprop, RmspropConfig};
pub use sde::{
    sde_entropy, sde_exploration_matrices, sde_log_prob, sde_log_prob_backward, sde_sample, sde_variance,
    sde_variance_backward, SDE_EPSILON,
};
pub use serialize::{load, load_from, save, save_to, FORMAT_VERSION, MAGIC};
pub use update::{clip_grad_norm, clip_grad_norm_many, polyak_update};

//! The multilayer perceptron: `Linear → [LayerNorm] → activation → … → Linear → output
//! activation`, its forward pass with the activations cached for the backward pass, and the
//! hand-derived backward pass that accumulates parameter gradients and optionally dL/dinput.
//!
//! Parameters live in one flat `Vec<f32>`, layer after layer, each as its weight matrix
//! (`out × in`, row-major — PyTorch's `nn.Linear.weight` layout) followed by its bias (`out`)
//! and, for a hidden layer of a spec with `layer_norm`, the normalization's gain then bias
//! (`out` each; see [`super::norm`]). One flat vector makes Adam, clipping and Polyak
//! averaging single loops over the network.

use std::cell::RefCell;
use std::fmt;

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::feature_major;
use super::matmul::{self, Epilogue, Init};
use super::norm;
use super::NnError;

/// Batches smaller than this (a single row: acting) go through the row loops, which read W
/// as stored; the batched kernel first transposes W (in·out moves). Measured with
/// `benches/nn.rs` (2×64 and 2×256 actors): from batch 2 up the kernel is faster (1.70 against
/// 1.99 µs at 2×64, batch 2; 31.5 against 37.2 µs at 2×256, batch 4).
const SMALL_BATCH: usize = 2;

/// From this batch up, a network without layer normalization may run its forward pass on
/// the batch laid out feature by feature ([`feature_major`]), which reads W as stored
/// instead of gathering Wᵀ; below it the panels would fill a fraction of a vector's lanes.
const FEATURE_MAJOR_BATCH: usize = 16;

/// The nonlinearity after a layer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    /// `max(x, 0)`.
    Relu,
    /// `tanh(x)`.
    Tanh,
    /// No nonlinearity (`x`).
    Identity,
}

impl Activation {
    /// Applies the activation in place.
    fn apply(self, y: &mut [f32]) {
        match self {
            Activation::Relu => y.iter_mut().for_each(|v| *v = v.max(0.0)),
            Activation::Tanh => super::tanh::tanh_in_place(y),
            Activation::Identity => {}
        }
    }

    /// `d ← d ⊙ f'(z)`, written in terms of the activation's output `a = f(z)` (what the
    /// cache keeps).
    fn backward(self, a: &[f32], d: &mut [f32]) {
        match self {
            // Branch-free select: the branchy form measured 40% slower in the prototype.
            Activation::Relu => d.iter_mut().zip(a).for_each(|(d, &a)| *d = if a > 0.0 { *d } else { 0.0 }),
            Activation::Tanh => d.iter_mut().zip(a).for_each(|(d, &a)| *d *= 1.0 - a * a),
            Activation::Identity => {}
        }
    }

    /// `d · f'(z)` for one element, from the activation's output `a = f(z)`; the same
    /// operations as [`Activation::backward`].
    #[inline(always)]
    pub(crate) fn grad_one(self, a: f32, d: f32) -> f32 {
        match self {
            Activation::Relu => {
                if a > 0.0 {
                    d
                } else {
                    0.0
                }
            }
            Activation::Tanh => d * (1.0 - a * a),
            Activation::Identity => d,
        }
    }

    /// The code of the activation in the binary file format.
    pub(crate) fn code(self) -> u8 {
        match self {
            Activation::Relu => 0,
            Activation::Tanh => 1,
            Activation::Identity => 2,
        }
    }

    /// The activation with a file-format code, if there is one.
    pub(crate) fn from_code(code: u8) -> Option<Self> {
        match code {
            0 => Some(Activation::Relu),
            1 => Some(Activation::Tanh),
            2 => Some(Activation::Identity),
            _ => None,
        }
    }
}

/// The shape of a network: `input → hidden[0] → … → hidden[n-1] → output`.
///
/// In a TOML preset: `{ input = 3, hidden = [64, 64], output = 1, activation = "relu",
/// output_activation = "identity" }` (`layer_norm = true` adds layer normalization).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub struct MlpSpec {
    /// Width of the input (observation size, or observation + action for a critic).
    pub input: usize,
    /// Widths of the hidden layers, in order; empty for a single linear layer.
    pub hidden: Vec<usize>,
    /// Width of the output.
    pub output: usize,
    /// Activation after every hidden layer.
    pub activation: Activation,
    /// Activation after the output layer (`Tanh` for a deterministic actor, usually `Identity`).
    pub output_activation: Activation,
    /// Layer normalization with learnable gain and bias after every hidden layer's linear
    /// map, before its activation (default false; the output layer is never normalized).
    #[serde(default)]
    pub layer_norm: bool,
}

/// Refuses widths whose parameter count would not fit in memory: a larger number is either a
/// typo or a corrupted file.
const MAX_PARAMS: usize = 1 << 31;

impl MlpSpec {
    /// Checks that every width is at least 1 and that the parameter count is sane.
    pub fn validate(&self) -> Result<(), NnError> {
        if self.input == 0 || self.output == 0 || self.hidden.contains(&0) {
            return Err(NnError::InvalidSpec(format!(
                "every layer width must be at least 1, got input {}, hidden {:?}, output {}",
                self.input, self.hidden, self.output
            )));
        }
        match self.checked_num_params() {
            Some(n) if n <= MAX_PARAMS => Ok(()),
            _ => Err(NnError::InvalidSpec(format!(
                "widths input {}, hidden {:?}, output {} give more than {MAX_PARAMS} parameters",
                self.input, self.hidden, self.output
            ))),
        }
    }

    /// The number of parameters (weights and biases) of a network of this shape.
    pub fn num_params(&self) -> usize {
        self.checked_num_params().expect("parameter count overflows usize")
    }

    fn checked_num_params(&self) -> Option<usize> {
        let linear = self
            .widths()
            .windows(2)
            .try_fold(0usize, |acc, w| acc.checked_add(w[1].checked_mul(w[0])?.checked_add(w[1])?))?;
        let norms = if self.layer_norm {
            self.hidden.iter().try_fold(0usize, |acc, &h| acc.checked_add(h))?
        } else {
            0
        };
        linear.checked_add(norms.checked_mul(2)?)
    }

    /// `[input, hidden…, output]`.
    fn widths(&self) -> Vec<usize> {
        let mut w = Vec::with_capacity(self.hidden.len() + 2);
        w.push(self.input);
        w.extend_from_slice(&self.hidden);
        w.push(self.output);
        w
    }
}

/// Where one linear layer sits in the flat parameter vector.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LayerInfo {
    /// Input width of the layer.
    pub input: usize,
    /// Output width of the layer.
    pub output: usize,
    /// Offset of the weight matrix (`output × input`, row-major) in [`Mlp::params`].
    pub weight_offset: usize,
    /// Offset of the bias (`output` values) in [`Mlp::params`]; always right after the weights.
    pub bias_offset: usize,
    /// Offset of the layer normalization's gain (`output` values, then as many for its
    /// bias) right after the bias, for a hidden layer of a spec with `layer_norm`.
    pub norm_offset: Option<usize>,
    /// The activation applied after this layer.
    pub activation: Activation,
}

fn layout(spec: &MlpSpec) -> Vec<LayerInfo> {
    let widths = spec.widths();
    let n_layers = widths.len() - 1;
    let mut offset = 0;
    (0..n_layers)
        .map(|l| {
            let (input, output) = (widths[l], widths[l + 1]);
            let hidden = l + 1 < n_layers;
            let normed = spec.layer_norm && hidden;
            let info = LayerInfo {
                input,
                output,
                weight_offset: offset,
                bias_offset: offset + input * output,
                norm_offset: normed.then_some(offset + input * output + output),
                activation: if hidden { spec.activation } else { spec.output_activation },
            };
            offset += input * output + output + if normed { 2 * output } else { 0 };
            info
        })
        .collect()
}

/// A multilayer perceptron with its parameters in one flat `f32` vector.
///
/// Cloning gives an independent copy (a target network).
#[derive(Clone)]
pub struct Mlp {
    spec: MlpSpec,
    layers: Vec<LayerInfo>,
    params: Vec<f32>,
}

impl fmt::Debug for Mlp {
    // Parameters are left out: a network has tens of thousands of them.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Mlp").field("spec", &self.spec).field("num_params", &self.params.len()).finish()
    }
}

thread_local! {
    /// Ping-pong buffers for [`Mlp::predict`], so that acting allocates nothing after the
    /// first call on a thread and `Mlp` stays `Sync` (shareable by parallel evaluations).
    /// The third holds a transposed weight matrix for batched products.
    static PREDICT_SCRATCH: RefCell<(Vec<f32>, Vec<f32>, Vec<f32>)> =
        const { RefCell::new((Vec::new(), Vec::new(), Vec::new())) };
}

impl Mlp {
    /// A network with PyTorch's default `nn.Linear` initialization: every weight and bias of
    /// a layer drawn from `U(-1/√fan_in, 1/√fan_in)`, layer by layer, weights (row-major)
    /// before biases; layer normalizations start at gain 1 and bias 0 (`nn.LayerNorm`'s, with
    /// no draws). The same RNG state gives bit-identical parameters.
    ///
    /// # Panics
    /// If the spec is invalid (see [`MlpSpec::validate`]).
    pub fn new(spec: MlpSpec, rng: &mut impl Rng) -> Self {
        if let Err(e) = spec.validate() {
            panic!("Mlp::new: {e}");
        }
        let layers = layout(&spec);
        let mut params = vec![0.0f32; spec.num_params()];
        for l in &layers {
            let bound = 1.0 / (l.input as f32).sqrt();
            for p in &mut params[l.weight_offset..l.bias_offset + l.output] {
                *p = rng.random_range(-bound..bound);
            }
            if let Some(at) = l.norm_offset {
                params[at..at + l.output].fill(1.0);
            }
        }
        Self { spec, layers, params }
    }

    /// A network with the given parameters (in the layout of [`Mlp::params`]).
    pub fn from_params(spec: MlpSpec, params: Vec<f32>) -> Result<Self, NnError> {
        spec.validate()?;
        let expected = spec.num_params();
        if params.len() != expected {
            return Err(NnError::SizeMismatch {
                what: "parameters",
                expected: expected as u64,
                found: params.len() as u64,
            });
        }
        let layers = layout(&spec);
        Ok(Self { spec, layers, params })
    }

    /// The network's shape.
    pub fn spec(&self) -> &MlpSpec {
        &self.spec
    }

    /// The linear layers in order, with their place in the parameter vector.
    pub fn layers(&self) -> &[LayerInfo] {
        &self.layers
    }

    /// All parameters, layer by layer: weights (`out × in`, row-major) then biases.
    pub fn params(&self) -> &[f32] {
        &self.params
    }

    /// The parameters, writable (what an optimizer steps).
    pub fn params_mut(&mut self) -> &mut [f32] {
        &mut self.params
    }

    /// The number of parameters (the length of gradient and optimizer buffers).
    pub fn num_params(&self) -> usize {
        self.params.len()
    }

    /// Computes the outputs (`batch × output`, row-major) of `input` (`batch × input`,
    /// row-major), keeping in `cache` what [`Mlp::backward`] needs.
    ///
    /// Allocates nothing unless `batch` exceeds what the cache has held so far.
    ///
    /// # Panics
    /// If `input.len() != batch * spec.input` or the cache was made for another spec.
    pub fn forward<'c>(&self, input: &[f32], batch: usize, cache: &'c mut Cache) -> &'c [f32] {
        assert_eq!(input.len(), batch * self.spec.input, "Mlp::forward: input length is not batch × input");
        cache.prepare(&self.layers, batch);
        cache.acts[0][..input.len()].copy_from_slice(input);
        if self.feature_major(batch, true) {
            self.forward_in_panels(input, batch, cache);
        } else {
            let Cache { acts, wt, zhat, rstd, .. } = cache;
            for (l, layer) in self.layers.iter().enumerate() {
                let (before, after) = acts.split_at_mut(l + 1);
                let x = &before[l][..batch * layer.input];
                let y = &mut after[0][..batch * layer.output];
                let keep =
                    layer.norm_offset.map(|_| (&mut zhat[l][..batch * layer.output], &mut rstd[l][..batch]));
                self.layer_forward(layer, x, batch, y, wt, keep);
            }
        }
        &cache.acts[self.layers.len()][..batch * self.spec.output]
    }

    /// Whether a forward pass of `batch` rows runs feature by feature: from
    /// [`FEATURE_MAJOR_BATCH`] rows, without layer normalization, when rearranging the batch
    /// moves fewer values than gathering the weights would (the input and the output, and
    /// with `keep_hidden`, for a forward pass that a backward pass may follow, which reads
    /// every layer's output in rows, the hidden layers' outputs too), and when its panels
    /// leave no more vector lanes idle than the layers' widths do in rows (a batch of 100
    /// through 64-wide layers stays in rows; a 2-output layer in rows fills 2 lanes of 16).
    fn feature_major(&self, batch: usize, keep_hidden: bool) -> bool {
        #[cfg(test)]
        if let Some(panels) = tests::LAYOUT.get() {
            return panels && !self.spec.layer_norm && batch >= FEATURE_MAJOR_BATCH;
        }
        if self.spec.layer_norm || batch < FEATURE_MAJOR_BATCH {
            return false;
        }
        let hidden: usize = if keep_hidden { self.spec.hidden.iter().sum() } else { 0 };
        let output = if self.spec.output > 1 { self.spec.output } else { 0 };
        let moved = batch * (self.spec.input + hidden + output);
        let gathered: usize = self.layers.iter().filter(|l| l.output > 1).map(|l| l.input * l.output).sum();
        let idle_in_panels = feature_major::idle_lanes_in_panels(batch)
            * self.layers.iter().map(|l| l.input * l.output).sum::<usize>();
        let idle_in_rows = batch
            * self
                .layers
                .iter()
                .filter(|l| l.output > 1)
                .map(|l| l.input * feature_major::idle_lanes_in_rows(l.output))
                .sum::<usize>();
        moved < gathered && idle_in_panels <= idle_in_rows
    }

    /// [`Mlp::forward`] feature by feature: every layer's output is computed in panels,
    /// then laid out in rows in the cache for the backward pass (the input is there already).
    fn forward_in_panels(&self, input: &[f32], batch: usize, cache: &mut Cache) {
        let Cache { acts, panels, widths, .. } = cache;
        for (p, &w) in panels.iter_mut().zip(widths.iter()) {
            if p.len() < batch * w {
                p.resize(batch * w, 0.0);
            }
        }
        feature_major::pack(input, batch, self.spec.input, &mut panels[0][..input.len()]);
        for (l, layer) in self.layers.iter().enumerate() {
            let (before, after) = panels.split_at_mut(l + 1);
            let y = &mut after[0][..batch * layer.output];
            self.layer_forward_in_panels(layer, &before[l][..batch * layer.input], batch, y);
            feature_major::unpack(y, batch, layer.output, &mut acts[l + 1][..batch * layer.output]);
        }
    }

    /// One layer's forward pass on panels ([`feature_major::layer_forward`]), ReLU in the
    /// kernel's stores; only for networks without layer normalization.
    fn layer_forward_in_panels(&self, layer: &LayerInfo, xt: &[f32], batch: usize, yt: &mut [f32]) {
        debug_assert!(layer.norm_offset.is_none());
        let w = &self.params[layer.weight_offset..layer.bias_offset];
        let b = &self.params[layer.bias_offset..layer.bias_offset + layer.output];
        let relu = layer.activation == Activation::Relu;
        let epilogue = if relu { Epilogue::Relu } else { Epilogue::None };
        feature_major::layer_forward(w, b, layer.input, layer.output, xt, batch, yt, epilogue);
        if !relu {
            layer.activation.apply(yt);
        }
    }

    /// Computes the outputs of `input` into `out` (`batch × output`) without a cache: for
    /// acting and evaluation. Gives the same values as [`Mlp::forward`] up to rounding
    /// (batch 1 sums in another order than a batched product).
    ///
    /// # Panics
    /// If `input` or `out` has the wrong length.
    pub fn predict(&self, input: &[f32], batch: usize, out: &mut [f32]) {
        assert_eq!(input.len(), batch * self.spec.input, "Mlp::predict: input length is not batch × input");
        assert_eq!(out.len(), batch * self.spec.output, "Mlp::predict: output length is not batch × output");
        let n = self.layers.len();
        PREDICT_SCRATCH.with(|cell| {
            let mut guard = cell.borrow_mut();
            let (a, b, wt) = &mut *guard;
            let panels = self.feature_major(batch, false);
            let widest = self.spec.hidden.iter().copied().chain(panels.then_some(self.spec.output)).max();
            let widest = widest.unwrap_or(0) * batch;
            if a.len() < widest {
                a.resize(widest, 0.0);
                b.resize(widest, 0.0);
            }
            let largest = if panels {
                batch * self.spec.input
            } else {
                self.layers.iter().map(|l| l.input * l.output).max().unwrap_or(0)
            };
            if batch >= SMALL_BATCH && wt.len() < largest {
                wt.resize(largest, 0.0);
            }
            if panels {
                return self.predict_in_panels(input, batch, out, a, b, wt);
            }
            if n == 1 {
                self.layer_forward(&self.layers[0], input, batch, out, wt, None);
                return;
            }
            let (mut cur, mut next) = (a, b);
            for (l, layer) in self.layers.iter().enumerate() {
                let y_len = batch * layer.output;
                if l == 0 {
                    self.layer_forward(layer, input, batch, &mut cur[..y_len], wt, None);
                } else if l + 1 == n {
                    self.layer_forward(layer, &cur[..batch * layer.input], batch, out, wt, None);
                } else {
                    self.layer_forward(
                        layer,
                        &cur[..batch * layer.input],
                        batch,
                        &mut next[..y_len],
                        wt,
                        None,
                    );
                    std::mem::swap(&mut cur, &mut next);
                }
            }
        });
    }

    /// [`Mlp::predict`] feature by feature: the input is laid out in panels in `xt`, the
    /// layers alternate between `a` and `b`, and the output is laid out in rows again
    /// (a one-output network's panels are its rows, so its last layer writes `out`).
    fn predict_in_panels(
        &self,
        input: &[f32],
        batch: usize,
        out: &mut [f32],
        a: &mut [f32],
        b: &mut [f32],
        xt: &mut [f32],
    ) {
        let xt = &mut xt[..input.len()];
        feature_major::pack(input, batch, self.spec.input, xt);
        let n = self.layers.len();
        let (mut cur, mut next) = (a, b);
        for (l, layer) in self.layers.iter().enumerate() {
            let x = if l == 0 { &*xt } else { &cur[..batch * layer.input] };
            if l + 1 == n && layer.output == 1 {
                return self.layer_forward_in_panels(layer, x, batch, out);
            }
            self.layer_forward_in_panels(layer, x, batch, &mut next[..batch * layer.output]);
            std::mem::swap(&mut cur, &mut next);
        }
        feature_major::unpack(&cur[..out.len()], batch, self.spec.output, out);
    }

    /// `y = f(x Wᵀ + b)`, or `y = f(LN(x Wᵀ + b))` for a normalized layer, for one layer;
    /// `wt` is scratch for `Wᵀ` (at least in × out when `batch ≥ SMALL_BATCH`), `keep`
    /// where a normalized layer leaves ẑ and 1/σ for the backward pass.
    fn layer_forward(
        &self,
        layer: &LayerInfo,
        x: &[f32],
        batch: usize,
        y: &mut [f32],
        wt: &mut [f32],
        keep: Option<(&mut [f32], &mut [f32])>,
    ) {
        let (input, output) = (layer.input, layer.output);
        let w = &self.params[layer.weight_offset..layer.bias_offset];
        let b = &self.params[layer.bias_offset..layer.bias_offset + output];
        let fused = if batch < SMALL_BATCH {
            for (xr, yr) in x.chunks_exact(input).zip(y.chunks_exact_mut(output)) {
                matmul::matvec(w, xr, b, yr);
            }
            false
        } else {
            // ReLU goes into the kernel's stores unless a normalization comes between.
            let relu = layer.activation == Activation::Relu && layer.norm_offset.is_none();
            let epilogue = if relu { Epilogue::Relu } else { Epilogue::None };
            matmul::gemm_weights(batch, output, input, x, w, wt, y, Init::Bias(b), epilogue);
            relu
        };
        if let Some(at) = layer.norm_offset {
            let (gain, bias) = self.params[at..at + 2 * output].split_at(output);
            norm::forward(y, output, gain, bias, keep);
        }
        if !fused {
            layer.activation.apply(y);
        }
    }

    /// Backpropagates `grad_output` = dL/doutput (`batch × output`) through the last
    /// [`Mlp::forward`] done with `cache`: **adds** dL/dparams into `grads` (length
    /// [`Mlp::num_params`], same layout as the parameters) and, if asked, **writes**
    /// dL/dinput (`batch × input`) into `grad_input` — what DDPG/TD3/SAC need to push the
    /// critic's gradient into the actor.
    ///
    /// The cache's activations are left untouched (only its scratch space is written), so
    /// several backward passes may follow one forward pass.
    ///
    /// # Panics
    /// If a buffer has the wrong length or the cache was made for another spec.
    pub fn backward(
        &self,
        cache: &mut Cache,
        grad_output: &[f32],
        grads: &mut [f32],
        grad_input: Option<&mut [f32]>,
    ) {
        self.backprop(cache, grad_output, Some((grads, Grads::Add)), grad_input, true);
    }

    /// Like [`Mlp::backward`], but **writes** dL/dparams into `grads` rather than adding them:
    /// what an update that starts from zero gradients wants, without zeroing them first (the
    /// weight gradients' products then start from zero instead of reading the old values).
    /// The values are those `backward` adds to zeros, except that a gradient of exactly zero
    /// may come out as −0 where `backward` gives 0 + (−0) = +0, which no optimizer tells apart.
    ///
    /// # Panics
    /// If a buffer has the wrong length or the cache was made for another spec.
    pub fn backward_write(
        &self,
        cache: &mut Cache,
        grad_output: &[f32],
        grads: &mut [f32],
        grad_input: Option<&mut [f32]>,
    ) {
        self.backprop(cache, grad_output, Some((grads, Grads::Write)), grad_input, true);
    }

    /// Like [`Mlp::backward`], but only **writes** dL/dinput (`batch × input`) into
    /// `grad_input` and computes no parameter gradient: how an actor's loss reaches the
    /// actor through a critic whose own parameters it does not train (a third fewer
    /// multiply-adds than [`Mlp::backward`] into a discarded buffer).
    ///
    /// # Panics
    /// If a buffer has the wrong length or the cache was made for another spec.
    pub fn backward_input(&self, cache: &mut Cache, grad_output: &[f32], grad_input: &mut [f32]) {
        self.backprop(cache, grad_output, None, Some(grad_input), true);
    }

    /// Like [`Mlp::backward`], but `grad_preactivation` is dL/dz of the output layer's values
    /// *before* its activation (`batch × output`): the caller has already taken the gradient
    /// through the output activation, and may add terms that act on z itself — a penalty on
    /// a tanh actor's pre-activation, whose gradient does not vanish where tanh saturates.
    ///
    /// # Panics
    /// If a buffer has the wrong length or the cache was made for another spec.
    pub fn backward_preactivation(&self, cache: &mut Cache, grad_preactivation: &[f32], grads: &mut [f32]) {
        self.backprop(cache, grad_preactivation, Some((grads, Grads::Add)), None, false);
    }

    /// The output layer's values before its activation, z = W h + b (`batch × output`), of the
    /// last [`Mlp::forward`] done with `cache`, written into `out`. For a tanh output, z is
    /// what `atanh` of the output cannot recover once tanh rounds to ±1.
    ///
    /// # Panics
    /// If `out` is not `batch × output` or the cache was made for another spec.
    pub fn output_preactivation(&self, cache: &Cache, out: &mut [f32]) {
        let batch = cache.batch;
        assert!(
            cache.matches(&self.layers),
            "Mlp::output_preactivation: the cache was made for another network shape"
        );
        assert_eq!(
            out.len(),
            batch * self.spec.output,
            "Mlp::output_preactivation: out is not batch × output"
        );
        let n = self.layers.len();
        let layer = &self.layers[n - 1];
        let w = &self.params[layer.weight_offset..layer.bias_offset];
        let b = &self.params[layer.bias_offset..layer.bias_offset + layer.output];
        let h = &cache.acts[n - 1][..batch * layer.input];
        for (hr, zr) in h.chunks_exact(layer.input).zip(out.chunks_exact_mut(layer.output)) {
            matmul::matvec(w, hr, b, zr);
        }
    }

    fn backprop(
        &self,
        cache: &mut Cache,
        grad_output: &[f32],
        mut grads: Option<(&mut [f32], Grads)>,
        mut grad_input: Option<&mut [f32]>,
        through_output_activation: bool,
    ) {
        if let Some((g, _)) = &grads {
            assert_eq!(g.len(), self.params.len(), "Mlp::backward: grads length is not num_params");
        }
        let batch = cache.batch;
        assert!(cache.matches(&self.layers), "Mlp::backward: the cache was made for another network shape");
        assert_eq!(
            grad_output.len(),
            batch * self.spec.output,
            "Mlp::backward: grad_output is not batch × output"
        );
        if let Some(gi) = &grad_input {
            assert_eq!(gi.len(), batch * self.spec.input, "Mlp::backward: grad_input is not batch × input");
        }
        let Cache { acts, delta, delta_next, wt, zhat, rstd, .. } = cache;
        let n = self.layers.len();

        // δ_L = dL/dy ⊙ f'(z_L)
        let dz = &mut delta[..grad_output.len()];
        dz.copy_from_slice(grad_output);
        if through_output_activation {
            self.layers[n - 1].activation.backward(&acts[n][..grad_output.len()], dz);
        }

        for l in (0..n).rev() {
            let layer = &self.layers[l];
            let (input, output) = (layer.input, layer.output);
            let dz = &delta[..batch * output];
            let x = &acts[l][..batch * input];
            let w = &self.params[layer.weight_offset..layer.bias_offset];

            // dW += δᵀ X, db += Σ_batch δ (or = for Grads::Write)
            if let Some((grads, mode)) = grads.as_mut() {
                let write = *mode == Grads::Write;
                let init = if write { Init::Zero } else { Init::Acc };
                let (gw, gb) =
                    grads[layer.weight_offset..layer.bias_offset + output].split_at_mut(input * output);
                if batch < SMALL_BATCH {
                    if write {
                        gw.fill(0.0);
                        gb.fill(0.0);
                    }
                    for (dzr, xr) in dz.chunks_exact(output).zip(x.chunks_exact(input)) {
                        matmul::outer_acc(dzr, xr, gw, gb);
                    }
                } else if input < matmul::VECTOR && output >= matmul::VECTOR {
                    // Few inputs (a first layer reading 3–4 observations) would fill `input`
                    // of a vector's lanes; dWᵀ = Xᵀ δ puts the outputs in the lanes instead
                    // (half the multiply-adds at 4 inputs), then its transpose is added.
                    let t = &mut wt[..input * output];
                    matmul::gemm(
                        input,
                        output,
                        batch,
                        x,
                        1,
                        input,
                        dz,
                        output,
                        t,
                        output,
                        Init::Zero,
                        Epilogue::None,
                    );
                    for (j, row) in gw.chunks_exact_mut(input).enumerate() {
                        for (p, g) in row.iter_mut().enumerate() {
                            *g = if write { t[p * output + j] } else { *g + t[p * output + j] };
                        }
                    }
                    matmul::col_sum(dz, gb, init);
                } else {
                    // δᵀ is read in place (element (j, i) at i·out + j): A is only broadcast.
                    matmul::gemm(
                        output,
                        input,
                        batch,
                        dz,
                        1,
                        output,
                        x,
                        input,
                        gw,
                        input,
                        init,
                        Epilogue::None,
                    );
                    matmul::col_sum(dz, gb, init);
                }
            }

            // dX = δ W, then through the previous layer's activation: δ_{l-1} = dX ⊙ f'(z_{l-1}).
            let dx: &mut [f32] = if l > 0 {
                &mut delta_next[..batch * input]
            } else if let Some(gi) = grad_input.as_deref_mut() {
                gi
            } else {
                break;
            };
            if batch < SMALL_BATCH {
                for (dzr, dxr) in dz.chunks_exact(output).zip(dx.chunks_exact_mut(input)) {
                    matmul::vecmat(dzr, w, dxr);
                }
                if l > 0 {
                    self.layers[l - 1].activation.backward(x, dx);
                }
            } else {
                // The activation derivative is applied as the product is stored.
                let epilogue =
                    if l > 0 { Epilogue::Grad(self.layers[l - 1].activation, x) } else { Epilogue::None };
                matmul::gemm(batch, input, output, dz, output, 1, w, input, dx, input, Init::Zero, epilogue);
            }
            if l > 0 {
                // Through the layer below's normalization: dL/dy → dL/dz, and its gain and bias.
                let below = &self.layers[l - 1];
                if let Some(at) = below.norm_offset {
                    let gain = &self.params[at..at + input];
                    let param_grads = grads.as_mut().map(|(g, mode)| {
                        let g = &mut g[at..at + 2 * input];
                        if *mode == Grads::Write {
                            g.fill(0.0);
                        }
                        g.split_at_mut(input)
                    });
                    norm::backward(
                        dx,
                        input,
                        gain,
                        &zhat[l - 1][..batch * input],
                        &rstd[l - 1][..batch],
                        param_grads,
                    );
                }
                std::mem::swap(delta, delta_next);
            }
        }
    }
}

/// Whether a backward pass adds the parameter gradients to the buffer or writes them.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Grads {
    Add,
    Write,
}

/// What a forward pass keeps for the backward pass: every layer's output (and a copy of the
/// input), plus scratch space for the backward pass. Sized for a maximum batch; a larger
/// batch makes it grow (the only allocation of the engine's hot path).
#[derive(Clone, Debug)]
pub struct Cache {
    /// `[input, hidden…, output]` of the spec the cache was made for.
    widths: Vec<usize>,
    /// The batch size the buffers can hold.
    capacity: usize,
    /// The batch of the last forward pass.
    batch: usize,
    /// `acts[0]` is the input, `acts[l + 1]` the output of layer `l` after its activation.
    acts: Vec<Vec<f32>>,
    /// δ of the layer being backpropagated, and the one being formed for the layer below.
    delta: Vec<f32>,
    delta_next: Vec<f32>,
    /// Scratch for one layer's transposed weight matrix in a batched forward pass.
    wt: Vec<f32>,
    /// Like `acts`, in panels ([`feature_major`]), for a forward pass feature by feature;
    /// grown on the first such pass.
    panels: Vec<Vec<f32>>,
    /// Whether the spec normalizes its hidden layers.
    layer_norm: bool,
    /// Per layer, ẑ (`batch × width`) and 1/√(σ² + ε) (`batch`) of its normalization; empty
    /// for layers without one.
    zhat: Vec<Vec<f32>>,
    rstd: Vec<Vec<f32>>,
}

impl Cache {
    /// A cache for networks of shape `spec` and batches of up to `max_batch` rows.
    pub fn new(spec: &MlpSpec, max_batch: usize) -> Self {
        let mut cache = Cache {
            widths: spec.widths(),
            capacity: 0,
            batch: 0,
            acts: Vec::new(),
            delta: Vec::new(),
            delta_next: Vec::new(),
            wt: Vec::new(),
            panels: Vec::new(),
            layer_norm: spec.layer_norm,
            zhat: Vec::new(),
            rstd: Vec::new(),
        };
        cache.acts = cache.widths.iter().map(|_| Vec::new()).collect();
        cache.panels = cache.widths.iter().map(|_| Vec::new()).collect();
        let layers = cache.widths.len() - 1;
        cache.zhat = (0..layers).map(|_| Vec::new()).collect();
        cache.rstd = (0..layers).map(|_| Vec::new()).collect();
        cache.grow(max_batch);
        cache
    }

    /// The batch size the cache holds without growing.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// The batch size of the last forward pass.
    pub fn batch(&self) -> usize {
        self.batch
    }

    /// The outputs of the last forward pass (`batch × output`).
    pub fn output(&self) -> &[f32] {
        let last = self.widths.len() - 1;
        &self.acts[last][..self.batch * self.widths[last]]
    }

    /// The last hidden layer's activations of the last forward pass (`batch × width`), or
    /// the input for a network without hidden layers: the features the output layer reads
    /// (what gSDE's noise is a function of).
    pub fn last_hidden(&self) -> &[f32] {
        let at = self.widths.len() - 2;
        &self.acts[at][..self.batch * self.widths[at]]
    }

    fn matches(&self, layers: &[LayerInfo]) -> bool {
        self.widths.len() == layers.len() + 1
            && self.widths[0] == layers[0].input
            && layers.iter().zip(&self.widths[1..]).all(|(l, &w)| l.output == w)
            && layers.iter().enumerate().all(|(i, l)| l.norm_offset.is_some() == self.normed(i))
    }

    fn grow(&mut self, batch: usize) {
        if batch <= self.capacity && !self.acts.is_empty() {
            return;
        }
        self.capacity = batch.max(self.capacity);
        for (a, &w) in self.acts.iter_mut().zip(&self.widths) {
            a.resize(self.capacity * w, 0.0);
        }
        let widest = self.widths.iter().copied().max().unwrap_or(0);
        self.delta.resize(self.capacity * widest, 0.0);
        self.delta_next.resize(self.capacity * widest, 0.0);
        let largest = self.widths.windows(2).map(|w| w[0] * w[1]).max().unwrap_or(0);
        self.wt.resize(largest, 0.0);
        let layers = self.widths.len() - 1;
        for l in 0..layers {
            if self.normed(l) {
                self.zhat[l].resize(self.capacity * self.widths[l + 1], 0.0);
                self.rstd[l].resize(self.capacity, 0.0);
            }
        }
    }

    /// Whether layer `l` is normalized (a hidden layer of a `layer_norm` spec).
    fn normed(&self, l: usize) -> bool {
        self.layer_norm && l + 2 < self.widths.len()
    }

    fn prepare(&mut self, layers: &[LayerInfo], batch: usize) {
        assert!(self.matches(layers), "Mlp::forward: the cache was made for another network shape");
        self.grow(batch);
        self.batch = batch;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use std::cell::Cell;

    thread_local! {
        /// `Some(true)`: every forward pass that may run feature by feature does; `Some(false)`:
        /// none does; `None`: [`Mlp::feature_major`] decides.
        pub(super) static LAYOUT: Cell<Option<bool>> = const { Cell::new(None) };
    }

    fn laid_out<T>(panels: bool, f: impl FnOnce() -> T) -> T {
        LAYOUT.set(Some(panels));
        let out = f();
        LAYOUT.set(None);
        out
    }

    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// Forward passes feature by feature give the bits of forward passes in rows: the
    /// outputs, the cached activations (so the backward pass's gradients) and predict's
    /// outputs, for one-output and wider networks, every activation, no hidden layer, and
    /// batches whose last panels are partial.
    #[test]
    fn forward_passes_in_panels_give_the_bits_of_forward_passes_in_rows() {
        use Activation::*;
        let specs = [
            (4, vec![256, 256], 2, Relu, Identity),
            (3, vec![64, 64], 1, Relu, Identity),
            (17, vec![7], 5, Tanh, Tanh),
            (3, vec![], 3, Relu, Identity),
            (5, vec![40, 33], 1, Tanh, Identity),
            (2, vec![16], 9, Identity, Relu),
        ];
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(7);
        for (input, hidden, output, activation, output_activation) in specs {
            let spec = MlpSpec { input, hidden, output, activation, output_activation, layer_norm: false };
            let net = Mlp::new(spec.clone(), &mut rng);
            for batch in [16, 17, 33, 64, 65, 100] {
                let x: Vec<f32> = (0..batch * input).map(|i| (i as f32 * 0.37).sin() * 2.0).collect();
                let dy: Vec<f32> = (0..batch * output).map(|i| (i as f32 * 0.53).cos()).collect();
                let run = |panels: bool| {
                    laid_out(panels, || {
                        let mut cache = Cache::new(&spec, batch);
                        let y = net.forward(&x, batch, &mut cache).to_vec();
                        let mut grads = vec![0.0; net.num_params()];
                        let mut gi = vec![0.0; batch * input];
                        net.backward(&mut cache, &dy, &mut grads, Some(&mut gi));
                        let mut p = vec![f32::NAN; batch * output];
                        net.predict(&x, batch, &mut p);
                        (bits(&y), bits(cache.last_hidden()), bits(&grads), bits(&gi), bits(&p))
                    })
                };
                assert_eq!(run(true), run(false), "{spec:?}, batch {batch}");
            }
        }
    }

    /// `backward_write` over gradients full of NaN gives what `backward` adds to zeros, on
    /// every path of the weight gradients: one row, a few inputs (dWᵀ), one output, the
    /// blocked product, and normalized layers.
    #[test]
    fn backward_write_gives_what_backward_adds_to_zeros() {
        use Activation::*;
        let specs = [
            (4, vec![256, 256], 2, Relu, Identity, false),
            (3, vec![64, 64], 1, Relu, Identity, false),
            (17, vec![7], 5, Tanh, Tanh, false),
            (6, vec![24, 12], 3, Tanh, Identity, true),
        ];
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(11);
        for (input, hidden, output, activation, output_activation, layer_norm) in specs {
            let spec = MlpSpec { input, hidden, output, activation, output_activation, layer_norm };
            let net = Mlp::new(spec.clone(), &mut rng);
            for batch in [1, 2, 16, 64] {
                let x: Vec<f32> = (0..batch * input).map(|i| (i as f32 * 0.29).sin() * 2.0).collect();
                let dy: Vec<f32> = (0..batch * output).map(|i| (i as f32 * 0.71).cos()).collect();
                let mut cache = Cache::new(&spec, batch);
                net.forward(&x, batch, &mut cache);
                let mut added = vec![0.0; net.num_params()];
                net.backward(&mut cache, &dy, &mut added, None);
                let mut written = vec![f32::NAN; net.num_params()];
                let mut gi = vec![0.0; batch * input];
                net.backward_write(&mut cache, &dy, &mut written, Some(&mut gi));
                assert!(added.iter().any(|&g| g != 0.0), "{spec:?}, batch {batch}");
                assert_eq!(written, added, "{spec:?}, batch {batch}");
                // A second pass writes the same values again rather than adding to them.
                net.backward_write(&mut cache, &dy, &mut written, None);
                assert_eq!(written, added, "{spec:?}, batch {batch}: a second pass");
            }
        }
    }

    /// The layout is chosen by the values it moves and the lanes it leaves idle: a DQN's
    /// [256, 256] network at batch 64 runs feature by feature, TD3's [400, 300] critic at
    /// batch 256 in rows when a backward pass follows and feature by feature when none does,
    /// a [64, 64] actor at batch 96 feature by feature but at 100 in rows; small batches and
    /// normalized layers always in rows.
    #[test]
    fn the_layout_follows_the_values_it_moves() {
        let spec = |input, hidden: &[usize], output| MlpSpec {
            input,
            hidden: hidden.to_vec(),
            output,
            activation: Activation::Relu,
            output_activation: Activation::Identity,
            layer_norm: false,
        };
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(0);
        let dqn = Mlp::new(spec(4, &[256, 256], 2), &mut rng);
        assert!(dqn.feature_major(64, true) && dqn.feature_major(64, false));
        assert!(!dqn.feature_major(8, false));
        let critic = Mlp::new(spec(4, &[400, 300], 1), &mut rng);
        assert!(!critic.feature_major(256, true) && critic.feature_major(256, false));
        let normed = Mlp::new(MlpSpec { layer_norm: true, ..spec(4, &[256, 256], 2) }, &mut rng);
        assert!(!normed.feature_major(64, false));
        // TD3's actor in RLtools' configuration: 100 samples fill their last panel 4 wide.
        let actor = Mlp::new(spec(3, &[64, 64], 1), &mut rng);
        assert!(!actor.feature_major(100, false) && actor.feature_major(96, false));
    }
}

//! Weight initializations beyond the default one of [`Mlp::new`].

use super::Mlp;
use rand_distr::StandardNormal;
use rand_pcg::Pcg64Mcg;

/// Orthogonal initialization (Saxe et al., 2014; `torch.nn.init.orthogonal_`): every weight
/// matrix of `net` becomes `gain ×` a matrix with orthonormal rows or columns (the Q of a QR
/// decomposition of a Gaussian matrix, signs fixed by R's diagonal), with `hidden_gain` for
/// hidden layers and `output_gain` for the last; biases become 0.
pub fn orthogonal_init(net: &mut Mlp, hidden_gain: f64, output_gain: f64, rng: &mut Pcg64Mcg) {
    use rand::Rng;
    let layers = net.layers().to_vec();
    let n = layers.len();
    let params = net.params_mut();
    for (l, layer) in layers.iter().enumerate() {
        let gain = if l + 1 == n { output_gain } else { hidden_gain };
        let (rows, cols) = (layer.output, layer.input);
        let (big, small) = (rows.max(cols), rows.min(cols));
        let a = nalgebra::DMatrix::<f64>::from_fn(big, small, |_, _| rng.sample(StandardNormal));
        let qr = a.qr();
        let (mut q, r) = (qr.q(), qr.r());
        for j in 0..small {
            if r[(j, j)] < 0.0 {
                q.column_mut(j).neg_mut();
            }
        }
        let w = &mut params[layer.weight_offset..layer.bias_offset];
        for i in 0..rows {
            for j in 0..cols {
                // q is big × small; a wide matrix (rows < cols) is its transpose.
                let v = if rows >= cols { q[(i, j)] } else { q[(j, i)] };
                w[i * cols + j] = (gain * v) as f32;
            }
        }
        params[layer.bias_offset..layer.bias_offset + layer.output].fill(0.0);
    }
}

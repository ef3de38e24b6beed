//! A batch laid out feature by feature, the layout in which a layer's forward pass reads its
//! weight matrix as stored.
//!
//! With the samples in rows, a forward pass is `Y = X·Wᵀ`, and the kernels' vector lanes run
//! along Wᵀ's rows: Wᵀ is gathered from W on every product, one pass over the weights (7 %
//! of a DQN run at [256, 256] and batch 64, on Zen 5). Feature by feature it is `Yᵀ = W·Xᵀ`:
//! the lanes run along the batch and W is only broadcast, element by element, as it is
//! stored. Every element is the same chain of multiply-adds in the same order either way
//! (and a one-output layer's the same dot product, [`matmul::dot_columns`]), so both layouts
//! give the same bits; the layout is a question of speed alone.
//!
//! The batch is cut into panels of [`panel_width`] samples (the last two may be narrower),
//! stored one after the other, each as its own `features × width` block: a panel's rows
//! are contiguous, so the panel that all of W's row blocks run over fills every L1 set
//! (a 256-deep panel of 32 samples is 32 KiB), where the rows of one `features × batch`
//! matrix 64 samples wide would fall 256 B apart, into half of the sets.

use super::isa::{isa, Isa};
use super::matmul::{self, Epilogue, Init};
use super::parallel;

/// Samples per panel: one or two of the widest kernel's vectors.
fn panel_width() -> usize {
    if isa() == Isa::Avx512 {
        32
    } else {
        16
    }
}

/// f32 lanes of the widest kernel's vectors.
fn vector_lanes() -> usize {
    if isa() == Isa::Avx512 {
        16
    } else {
        8
    }
}

/// The vector lanes a product over a batch in panels leaves idle per multiply-add of one
/// sample's row: its panels' partial vectors (a batch of 100 in panels of 32, 32, 32 and 4
/// fills 7 vectors of 16 lanes where 6.25 would do, so 12 lanes idle).
pub(crate) fn idle_lanes_in_panels(batch: usize) -> usize {
    let lanes = vector_lanes();
    panels(batch).map(|(_, w)| w.div_ceil(lanes) * lanes).sum::<usize>() - batch
}

/// The vector lanes a product with the batch in rows leaves idle per multiply-add of one
/// sample's row, for a layer of `outputs` outputs (its columns give the lanes).
pub(crate) fn idle_lanes_in_rows(outputs: usize) -> usize {
    let lanes = vector_lanes();
    outputs.div_ceil(lanes) * lanes - outputs
}

/// The panels of a batch, as (first sample, samples): [`panel_width`] each, except that a
/// last panel of one sample would make a product of one column, which the kernels compute
/// in the dot-product order of a one-output layer rather than in the order of the batch
/// laid out in rows; so the last two are then `width − 1` and 2.
fn panels(batch: usize) -> impl Iterator<Item = (usize, usize)> {
    let width = panel_width();
    let whole = batch / width;
    let (whole, tail) =
        if batch % width == 1 && whole > 0 { (whole - 1, width + 1) } else { (whole, batch % width) };
    let split = if tail > width { [width - 1, 2] } else { [tail, 0] };
    (0..whole)
        .map(move |p| (p * width, width))
        .chain(split.into_iter().scan(whole * width, |start, w| {
            let panel = (*start, w);
            *start += w;
            Some(panel)
        }))
        .filter(|&(_, w)| w > 0)
}

/// `out` = `x` (`batch × features`, samples in rows) in panels. Panel (s, w) starts at
/// `s · features`, since every panel before it holds `features` values per sample.
pub(crate) fn pack(x: &[f32], batch: usize, features: usize, out: &mut [f32]) {
    for (s, w) in panels(batch) {
        let at = s * features..(s + w) * features;
        matmul::transpose(&x[at.clone()], w, features, &mut out[at]);
    }
}

/// The inverse of [`pack`]: `out` (`batch × features`, samples in rows) from panels.
pub(crate) fn unpack(panels_in: &[f32], batch: usize, features: usize, out: &mut [f32]) {
    for (s, w) in panels(batch) {
        let at = s * features..(s + w) * features;
        matmul::transpose(&panels_in[at.clone()], features, w, &mut out[at]);
    }
}

/// One layer's `Yᵀ = f(W·Xᵀ + b)` on a batch in panels: `w` is `output × input` (row-major),
/// `xt` the input's panels, `yt` the output's; `epilogue` applies the activation as the
/// results are stored (or `None`, for the caller to apply it).
#[allow(clippy::too_many_arguments)]
pub(crate) fn layer_forward(
    w: &[f32],
    bias: &[f32],
    input: usize,
    output: usize,
    xt: &[f32],
    batch: usize,
    yt: &mut [f32],
    epilogue: Epilogue<'_>,
) {
    assert!(xt.len() >= batch * input && yt.len() >= batch * output, "layer_forward: operand too short");
    // Over threads, each takes the next panel as it finishes one: one hand-out per layer,
    // where splitting every panel's product would be one per panel, each a few microseconds
    // of work for the threads to meet over.
    if output > 1 && output * input * batch >= parallel::MIN_WORK && parallel::threads() > 1 {
        let list: Vec<(usize, usize)> = panels(batch).collect();
        let out = parallel::Disjoint::new(yt);
        let split = parallel::for_each_index(list.len(), |i| {
            let (s, width) = list[i];
            // SAFETY: each panel's outputs are one piece's, taken once.
            let y = unsafe { out.part(s * output, width * output) };
            panel_forward(w, bias, input, output, &xt[s * input..(s + width) * input], width, y, epilogue);
        });
        if split {
            return;
        }
    }
    for (s, width) in panels(batch) {
        let x = &xt[s * input..(s + width) * input];
        let y = &mut yt[s * output..(s + width) * output];
        panel_forward(w, bias, input, output, x, width, y, epilogue);
    }
}

/// [`layer_forward`] on one panel of `width` samples.
#[allow(clippy::too_many_arguments)]
fn panel_forward(
    w: &[f32],
    bias: &[f32],
    input: usize,
    output: usize,
    x: &[f32],
    width: usize,
    y: &mut [f32],
    epilogue: Epilogue<'_>,
) {
    if output == 1 {
        matmul::dot_columns(width, input, w, x, width, y, Init::RowBias(bias), epilogue);
    } else {
        matmul::gemm(output, width, input, w, input, 1, x, width, y, width, Init::RowBias(bias), epilogue);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_panels_cover_the_batch_in_order_with_no_panel_of_one_sample() {
        for batch in 1..200 {
            let list: Vec<_> = panels(batch).collect();
            let mut next = 0;
            for &(s, w) in &list {
                assert_eq!(s, next, "batch {batch}: {list:?}");
                assert!(w >= 1 && w <= panel_width(), "batch {batch}: {list:?}");
                assert!(w > 1 || batch == 1, "batch {batch}: {list:?}");
                next += w;
            }
            assert_eq!(next, batch, "batch {batch}: {list:?}");
        }
    }

    #[test]
    fn unpack_inverts_pack() {
        for (batch, features) in [(16, 3), (33, 64), (64, 256), (100, 7), (65, 1)] {
            let x: Vec<f32> = (0..batch * features).map(|i| i as f32).collect();
            let mut packed = vec![0.0; x.len()];
            pack(&x, batch, features, &mut packed);
            for (s, w) in panels(batch) {
                for f in 0..features {
                    for j in 0..w {
                        assert_eq!(packed[s * features + f * w + j], x[(s + j) * features + f]);
                    }
                }
            }
            let mut back = vec![0.0; x.len()];
            unpack(&packed, batch, features, &mut back);
            assert_eq!(back, x, "batch {batch}, features {features}");
        }
    }
}

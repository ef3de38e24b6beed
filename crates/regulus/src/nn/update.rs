//! What changes a parameter or gradient vector besides the optimizer: gradient-norm clipping
//! and Polyak (soft target) averaging.

/// `Σ g²`: blocks of 256 are summed in 16 independent f32 lanes (vectorizable), and the
/// blocks are added in f64, so a long vector loses no precision.
fn sum_sq(g: &[f32]) -> f64 {
    const LANES: usize = 16;
    let mut total = 0.0f64;
    for block in g.chunks(256) {
        let mut acc = [0.0f32; LANES];
        let mut chunks = block.chunks_exact(LANES);
        for c in &mut chunks {
            for l in 0..LANES {
                acc[l] += c[l] * c[l];
            }
        }
        total += acc.iter().map(|&a| a as f64).sum::<f64>();
        total += chunks.remainder().iter().map(|&x| (x as f64) * (x as f64)).sum::<f64>();
    }
    total
}

/// Scales `grads` so that their 2-norm is at most `max_norm` and returns the norm **before**
/// clipping, as `torch.nn.utils.clip_grad_norm_`: the scale is `max_norm / (norm + 1e-6)`,
/// applied only when it is below 1. A non-finite norm is returned and the gradients are left
/// as they are.
pub fn clip_grad_norm(grads: &mut [f32], max_norm: f32) -> f32 {
    clip_grad_norm_many(&mut [grads], max_norm)
}

/// [`clip_grad_norm`] over several gradient vectors taken together (one norm over all of
/// them), as PyTorch does over all parameters of a module — e.g. PPO's actor, critic and
/// `log_std` when they share one optimizer.
pub fn clip_grad_norm_many(groups: &mut [&mut [f32]], max_norm: f32) -> f32 {
    let norm = groups.iter().map(|g| sum_sq(g)).sum::<f64>().sqrt() as f32;
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        for g in groups.iter_mut() {
            g.iter_mut().for_each(|x| *x *= coef);
        }
    }
    norm
}

/// Soft target update `θ' ← τ θ + (1 − τ) θ'` (DDPG, TD3, SAC); `τ = 1` copies.
///
/// # Panics
/// If the two vectors differ in length.
pub fn polyak_update(target: &mut [f32], source: &[f32], tau: f32) {
    assert_eq!(target.len(), source.len(), "polyak_update: target and source differ in length");
    let keep = 1.0 - tau;
    for (t, &s) in target.iter_mut().zip(source) {
        *t = *t * keep + s * tau;
    }
}

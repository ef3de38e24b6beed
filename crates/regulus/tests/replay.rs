//! Replay buffers: the ring, field round trips, the sampling laws of prioritized replay
//! (χ² goodness of fit, survey §3.2 eqs. 5–6), IS weights, β annealing, priority updates,
//! bit-exact save/load and clean errors for bad files.

mod common;
use common::counting_alloc::allocations;

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use regulus::replay::{
    load_replay, Batch, PrioritizedConfig, ProportionalReplay, RankReplay, ReplayBuffer, ReplayConfig,
    ReplayError, UniformReplay,
};

// --- helpers ---------------------------------------------------------------------------

const OBS: usize = 3;
const ACT: usize = 2;

/// Transition number `t`, with every field derived from `t` so that a row identifies itself.
fn transition(t: usize) -> ([f32; OBS], [f32; ACT], f32, [f32; OBS], bool) {
    let tf = t as f32;
    (
        [tf * 10.0, tf * 10.0 + 1.0, tf * 10.0 + 2.0],
        [-tf, -tf - 0.5],
        tf * 0.25,
        [tf * 10.0 + 0.5, tf * 10.0 + 1.5, tf * 10.0 + 2.5],
        t.is_multiple_of(3),
    )
}

fn push_t(buf: &mut dyn ReplayBuffer, t: usize) {
    let (o, a, r, n, d) = transition(t);
    buf.push(&o, &a, r, &n, d);
}

/// Which transition row `k` holds, after checking every field against it.
fn row_t(batch: &Batch, k: usize) -> usize {
    let t = (batch.rewards[k] * 4.0).round() as usize;
    let (o, a, r, n, d) = transition(t);
    assert_eq!(&batch.obs[k * OBS..(k + 1) * OBS], &o);
    assert_eq!(&batch.actions[k * ACT..(k + 1) * ACT], &a);
    assert_eq!(batch.rewards[k], r);
    assert_eq!(&batch.next_obs[k * OBS..(k + 1) * OBS], &n);
    assert_eq!(batch.terminated[k], if d { 1.0 } else { 0.0 });
    t
}

fn per(alpha: f64) -> PrioritizedConfig {
    PrioritizedConfig { alpha, ..PrioritizedConfig::default() }
}

fn all_kinds() -> Vec<ReplayConfig> {
    vec![ReplayConfig::Uniform, ReplayConfig::Proportional(per(0.6)), ReplayConfig::Rank(per(0.7))]
}

/// 20 distinct TD errors in no particular slot order.
fn td_errors_20() -> Vec<f32> {
    (0..20).map(|i| ((i * 7) % 20 + 1) as f32 * 0.37).collect()
}

/// Σ (O − E)² / E.
fn chi2(counts: &[u64], probs: &[f64]) -> f64 {
    let n: u64 = counts.iter().sum();
    counts
        .iter()
        .zip(probs)
        .map(|(&o, &p)| {
            let e = n as f64 * p;
            (o as f64 - e).powi(2) / e
        })
        .sum()
}

/// The 0.999 quantile of χ²(19).
const CHI2_19_999: f64 = 43.82;

fn draw_counts(buf: &mut dyn ReplayBuffer, batch_size: usize, draws: usize, seed: u64) -> Vec<u64> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let mut batch = Batch::new(batch_size, OBS, ACT);
    let mut counts = vec![0u64; buf.len()];
    for _ in 0..draws / batch_size {
        buf.sample(&mut rng, &mut batch);
        for &i in &batch.indices {
            counts[i] += 1;
        }
    }
    counts
}

/// P(i) of eq. 5 for the rank-based buffer: the slot with the k-th largest priority gets
/// k^−α / Σ_j j^−α.
fn rank_probs(priorities: &[f64], alpha: f64) -> Vec<f64> {
    let n = priorities.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| priorities[b].total_cmp(&priorities[a]));
    let z: f64 = (1..=n).map(|k| (k as f64).powf(-alpha)).sum();
    let mut p = vec![0.0; n];
    for (r, &i) in order.iter().enumerate() {
        p[i] = ((r + 1) as f64).powf(-alpha) / z;
    }
    p
}

fn proportional_probs(priorities: &[f64], alpha: f64) -> Vec<f64> {
    let z: f64 = priorities.iter().map(|p| p.powf(alpha)).sum();
    priorities.iter().map(|p| p.powf(alpha) / z).collect()
}

/// A 20-slot buffer whose priorities are |δ| + ε for `td_errors_20`, and those priorities.
fn filled_20(config: &ReplayConfig) -> (Box<dyn ReplayBuffer>, Vec<f64>) {
    let mut buf = config.build(20, OBS, ACT).unwrap();
    for t in 0..20 {
        push_t(buf.as_mut(), t);
    }
    let td = td_errors_20();
    let idx: Vec<usize> = (0..20).collect();
    buf.update_priorities(&idx, &td);
    let eps = PrioritizedConfig::default().epsilon;
    (buf, td.iter().map(|&d| d as f64 + eps).collect())
}

// --- the ring and the fields ------------------------------------------------------------

#[test]
fn uniform_ring_overwrites_the_oldest() {
    let mut buf = UniformReplay::new(5, OBS, ACT).unwrap();
    assert!(buf.is_empty());
    for t in 0..12 {
        push_t(&mut buf, t);
        assert_eq!(buf.len(), (t + 1).min(5));
    }
    assert_eq!(buf.capacity(), 5);
    let mut rng = Pcg64Mcg::seed_from_u64(1);
    let mut batch = Batch::new(8, OBS, ACT);
    let mut seen = [false; 12];
    for _ in 0..200 {
        buf.sample(&mut rng, &mut batch);
        for k in 0..8 {
            let t = row_t(&batch, k);
            assert!((7..12).contains(&t), "transition {t} should have been overwritten");
            assert_eq!(batch.indices[k], t % 5, "transition t lives in slot t mod capacity");
            seen[t] = true;
        }
        assert!(batch.weights.iter().all(|&w| w == 1.0));
    }
    assert!(seen[7..12].iter().all(|&s| s), "every stored transition is drawn");
}

#[test]
fn every_field_round_trips_for_every_kind() {
    for config in all_kinds() {
        let mut buf = config.build(10, OBS, ACT).unwrap();
        for t in 0..7 {
            push_t(buf.as_mut(), t);
        }
        let mut rng = Pcg64Mcg::seed_from_u64(2);
        let mut batch = Batch::new(16, OBS, ACT);
        let mut seen = [false; 7];
        for _ in 0..50 {
            buf.sample(&mut rng, &mut batch);
            for k in 0..16 {
                let t = row_t(&batch, k);
                assert_eq!(batch.indices[k], t, "{config:?}");
                seen[t] = true;
            }
        }
        assert!(seen.iter().all(|&s| s), "{config:?}: every transition is drawn");
    }
}

#[test]
fn prioritized_rings_overwrite_the_oldest_too() {
    for config in all_kinds() {
        let mut buf = config.build(4, OBS, ACT).unwrap();
        let mut rng = Pcg64Mcg::seed_from_u64(3);
        let mut batch = Batch::new(4, OBS, ACT);
        for t in 0..30 {
            push_t(buf.as_mut(), t);
            buf.sample(&mut rng, &mut batch);
            for k in 0..4 {
                let s = row_t(&batch, k);
                assert!(s <= t && s + 4 > t, "{config:?}: transition {s} drawn after pushing {t}");
            }
            let td: Vec<f32> = (0..4).map(|_| rng.random::<f32>() * 3.0).collect();
            buf.update_priorities(&batch.indices.clone(), &td);
        }
    }
}

// --- sampling laws ----------------------------------------------------------------------

#[test]
fn proportional_frequencies_fit_eq_p_alpha_by_chi2() {
    let alpha = 0.6;
    let config = ReplayConfig::Proportional(per(alpha));
    let (mut buf, p) = filled_20(&config);
    let target = proportional_probs(&p, alpha);
    // Batch 1 is i.i.d. multinomial, so the statistic follows χ²(19); batch 64 is stratified,
    // which only lowers it.
    for (batch_size, seed) in [(1, 11), (64, 12)] {
        let counts = draw_counts(buf.as_mut(), batch_size, 200_000, seed);
        let stat = chi2(&counts, &target);
        assert!(stat < CHI2_19_999, "batch {batch_size}: χ² = {stat} against the target");
        // The test has power: the same counts reject uniform draws and a wrong α.
        let uniform = vec![1.0 / 20.0; 20];
        assert!(chi2(&counts, &uniform) > 100.0 * CHI2_19_999);
        let wrong_alpha = chi2(&counts, &proportional_probs(&p, 0.5));
        assert!(wrong_alpha > 5.0 * CHI2_19_999, "α = 0.5 gives χ² = {wrong_alpha}");
    }
}

#[test]
fn rank_frequencies_fit_eq_5_by_chi2() {
    let alpha = 0.7;
    let config = ReplayConfig::Rank(per(alpha));
    let (mut buf, p) = filled_20(&config);
    let target = rank_probs(&p, alpha);
    for (batch_size, seed) in [(1, 21), (64, 22)] {
        let counts = draw_counts(buf.as_mut(), batch_size, 200_000, seed);
        let stat = chi2(&counts, &target);
        assert!(stat < CHI2_19_999, "batch {batch_size}: χ² = {stat} against the target");
        let uniform = vec![1.0 / 20.0; 20];
        assert!(chi2(&counts, &uniform) > 100.0 * CHI2_19_999);
        // Ranking by priority, not by slot: the law with ranks in slot order is rejected.
        let by_slot: Vec<f64> = rank_probs(&(0..20).map(|i| -(i as f64)).collect::<Vec<_>>(), alpha);
        assert!(chi2(&counts, &by_slot) > 100.0 * CHI2_19_999);
        // So is the proportional law with the same α.
        assert!(chi2(&counts, &proportional_probs(&p, alpha)) > 5.0 * CHI2_19_999);
    }
}

#[test]
fn rank_law_holds_for_fresh_transitions_and_a_partly_filled_buffer() {
    // 12 of 30 slots: 8 updated, then 4 pushed, which take the top ranks in push order.
    let alpha = 0.7;
    let mut buf = RankReplay::new(30, OBS, ACT, per(alpha)).unwrap();
    for t in 0..8 {
        push_t(&mut buf, t);
    }
    let td: Vec<f32> = (0..8).map(|i| ((i * 3) % 8 + 1) as f32).collect();
    buf.update_priorities(&(0..8).collect::<Vec<_>>(), &td);
    let mut rng = Pcg64Mcg::seed_from_u64(5);
    buf.sample(&mut rng, &mut Batch::new(1, OBS, ACT)); // rebuilds the order
    for t in 8..12 {
        push_t(&mut buf, t);
    }
    let mut p: Vec<f64> = td.iter().map(|&d| d as f64).collect();
    // Fresh slots 8, 9, 10, 11 rank 1..4: give them decreasing stand-in priorities above all.
    p.extend([104.0, 103.0, 102.0, 101.0]);
    let target = rank_probs(&p, alpha);
    let counts = draw_counts(&mut buf, 1, 100_000, 6);
    let stat = chi2(&counts, &target);
    // χ²(11) at 0.999 is 31.26.
    assert!(stat < 31.26, "χ² = {stat}");
}

#[test]
fn is_weights_are_eq_6_normalised_by_the_buffer_maximum() {
    let alpha = 0.6;
    for rank in [false, true] {
        let c = PrioritizedConfig { alpha, beta0: 0.4, beta_steps: 5, ..PrioritizedConfig::default() };
        let config = if rank { ReplayConfig::Rank(c) } else { ReplayConfig::Proportional(c) };
        let (mut buf, p) = filled_20(&config);
        let probs = if rank { rank_probs(&p, alpha) } else { proportional_probs(&p, alpha) };
        let n = probs.len() as f64;
        let mut rng = Pcg64Mcg::seed_from_u64(7);
        let mut batch = Batch::new(32, OBS, ACT);
        for call in 0..8u64 {
            let beta = (0.4 + 0.6 * call as f64 / 5.0).min(1.0);
            let w_max = probs.iter().map(|&q| (n * q).powf(-beta)).fold(0.0, f64::max);
            buf.sample(&mut rng, &mut batch);
            for k in 0..32 {
                let i = batch.indices[k];
                let want = (n * probs[i]).powf(-beta) / w_max;
                let got = batch.weights[k] as f64;
                assert!((got - want).abs() <= 1e-6 * want, "rank={rank} call {call}: w = {got}, want {want}");
                assert!(got > 0.0 && got <= 1.0);
            }
        }
    }
}

#[test]
fn beta_anneals_linearly_and_stops_at_one() {
    let c = PrioritizedConfig { beta0: 0.2, beta_steps: 8, ..PrioritizedConfig::default() };
    let mut prop = ProportionalReplay::new(4, OBS, ACT, c.clone()).unwrap();
    let mut rank = RankReplay::new(4, OBS, ACT, c).unwrap();
    push_t(&mut prop, 0);
    push_t(&mut rank, 0);
    let mut rng = Pcg64Mcg::seed_from_u64(8);
    let mut batch = Batch::new(2, OBS, ACT);
    for t in 0..12u64 {
        let want = if t >= 8 { 1.0 } else { 0.2 + 0.1 * t as f64 };
        assert!(
            (prop.priority_state().beta() - want).abs() < 1e-12,
            "step {t}: β = {}",
            prop.priority_state().beta()
        );
        assert!((rank.priority_state().beta() - want).abs() < 1e-12);
        assert_eq!(prop.priority_state().sample_calls(), t);
        prop.sample(&mut rng, &mut batch);
        rank.sample(&mut rng, &mut batch);
    }
    assert_eq!(prop.priority_state().beta(), 1.0);
    let instant = PrioritizedConfig { beta_steps: 0, ..PrioritizedConfig::default() };
    assert_eq!(ProportionalReplay::new(4, OBS, ACT, instant).unwrap().priority_state().beta(), 1.0);
}

#[test]
fn priority_updates_take_effect_and_new_transitions_get_the_maximum() {
    for rank in [false, true] {
        let config = if rank { ReplayConfig::Rank(per(0.7)) } else { ReplayConfig::Proportional(per(0.6)) };
        let mut buf = config.build(11, OBS, ACT).unwrap();
        for t in 0..10 {
            push_t(buf.as_mut(), t);
        }
        let idx: Vec<usize> = (0..10).collect();
        let mut td = vec![0.01f32; 10];
        td[3] = 100.0;
        buf.update_priorities(&idx, &td);
        let counts = draw_counts(buf.as_mut(), 8, 40_000, 9);
        let top = (0..10).max_by_key(|&i| counts[i]).unwrap();
        assert_eq!(top, 3, "rank={rank}: {counts:?}");
        td[3] = 0.01;
        td[7] = 50.0;
        buf.update_priorities(&idx, &td);
        let counts = draw_counts(buf.as_mut(), 8, 40_000, 10);
        let top = (0..10).max_by_key(|&i| counts[i]).unwrap();
        assert_eq!(top, 7, "rank={rank}: {counts:?}");
        // A new transition carries the maximum priority ever given (100 + ε): for the
        // proportional buffer it is now the likeliest, for the rank buffer it ranks first.
        push_t(buf.as_mut(), 10);
        let counts = draw_counts(buf.as_mut(), 8, 40_000, 11);
        let top = (0..11).max_by_key(|&i| counts[i]).unwrap();
        assert_eq!(top, 10, "rank={rank}: {counts:?}");
    }
    let mut prop = ProportionalReplay::new(3, OBS, ACT, per(1.0)).unwrap();
    for t in 0..3 {
        push_t(&mut prop, t);
    }
    assert_eq!(prop.priority_state().max_priority(), 1.0);
    prop.update_priorities(&[0, 1], &[-3.0, 1.0]);
    assert!((prop.priority_state().max_priority() - (3.0 + 1e-6)).abs() < 1e-12, "|δ| is used");
    let total = 3.0 + 1e-6 + 1.0 + 1e-6 + 1.0;
    assert!((prop.probability(0) - (3.0 + 1e-6) / total).abs() < 1e-12);
}

#[test]
fn uniform_ignores_priority_updates() {
    let mut buf = UniformReplay::new(20, OBS, ACT).unwrap();
    for t in 0..20 {
        push_t(&mut buf, t);
    }
    buf.update_priorities(&(0..20).collect::<Vec<_>>(), &td_errors_20());
    let counts = draw_counts(&mut buf, 32, 200_000, 13);
    assert!(chi2(&counts, &[1.0 / 20.0; 20]) < CHI2_19_999);
}

/// `sample_uniform` draws every stored slot with probability 1/N whatever the priorities
/// (χ² against uniform, and the prioritized law rejected), with weights 1, and leaves the
/// β schedule where it was.
#[test]
fn sample_uniform_ignores_priorities_and_the_beta_schedule() {
    for config in all_kinds() {
        let (mut buf, p) = filled_20(&config);
        let mut rng = Pcg64Mcg::seed_from_u64(15);
        let mut batch = Batch::new(32, OBS, ACT);
        let mut counts = vec![0u64; 20];
        for _ in 0..200_000 / 32 {
            buf.sample_uniform(&mut rng, &mut batch);
            for k in 0..32 {
                assert_eq!(row_t(&batch, k), batch.indices[k], "{config:?}: the row is its slot's");
                counts[batch.indices[k]] += 1;
            }
            assert!(batch.weights.iter().all(|&w| w == 1.0), "{config:?}");
        }
        assert!(chi2(&counts, &[1.0 / 20.0; 20]) < CHI2_19_999, "{config:?}: {counts:?}");
        let prioritized = match &config {
            ReplayConfig::Uniform => continue,
            ReplayConfig::Proportional(c) => proportional_probs(&p, c.alpha),
            ReplayConfig::Rank(c) => rank_probs(&p, c.alpha),
        };
        assert!(chi2(&counts, &prioritized) > 100.0 * CHI2_19_999, "{config:?}");
    }
    let c = PrioritizedConfig { beta0: 0.2, beta_steps: 8, ..PrioritizedConfig::default() };
    let mut rank = RankReplay::new(4, OBS, ACT, c.clone()).unwrap();
    let mut prop = ProportionalReplay::new(4, OBS, ACT, c).unwrap();
    push_t(&mut rank, 0);
    push_t(&mut prop, 0);
    let mut rng = Pcg64Mcg::seed_from_u64(16);
    for _ in 0..5 {
        rank.sample_uniform(&mut rng, &mut Batch::new(2, OBS, ACT));
        prop.sample_uniform(&mut rng, &mut Batch::new(2, OBS, ACT));
    }
    assert_eq!((rank.priority_state().sample_calls(), prop.priority_state().sample_calls()), (0, 0));
    assert_eq!((rank.priority_state().beta(), prop.priority_state().beta()), (0.2, 0.2));
}

#[test]
fn sampling_allocates_nothing() {
    for config in all_kinds() {
        let mut buf = config.build(1000, OBS, ACT).unwrap();
        let mut rng = Pcg64Mcg::seed_from_u64(14);
        let mut batch = Batch::new(64, OBS, ACT);
        let mut td = vec![0.0f32; 64];
        let before = allocations();
        // Pushes, wrap-around, updates and (for rank) order rebuilds, all in steady state.
        for t in 0..3000 {
            push_t(buf.as_mut(), t);
            buf.sample(&mut rng, &mut batch);
            buf.sample_uniform(&mut rng, &mut batch);
            for d in td.iter_mut() {
                *d = rng.random::<f32>();
            }
            buf.update_priorities(&batch.indices, &td);
        }
        assert_eq!(allocations(), before, "{config:?}");
    }
}

// --- save / load --------------------------------------------------------------------------

/// A buffer that has wrapped around and seen updates, with the rank order mid-way between
/// rebuilds (new, updated and overwritten slots all pending).
fn busy(config: &ReplayConfig, rng: &mut Pcg64Mcg) -> Box<dyn ReplayBuffer> {
    let mut buf = config.build(50, OBS, ACT).unwrap();
    let mut batch = Batch::new(16, OBS, ACT);
    for t in 0..83 {
        push_t(buf.as_mut(), t);
        if t >= 20 && t % 2 == 0 {
            buf.sample(rng, &mut batch);
            let td: Vec<f32> = (0..16).map(|_| rng.random::<f32>() * 2.0 - 1.0).collect();
            buf.update_priorities(&batch.indices, &td);
        }
    }
    buf
}

fn save_kinds() -> Vec<ReplayConfig> {
    let lazy = PrioritizedConfig { rank_stale_fraction: 0.6, beta_steps: 30, ..PrioritizedConfig::default() };
    vec![
        ReplayConfig::Uniform,
        ReplayConfig::Proportional(PrioritizedConfig { beta_steps: 30, ..PrioritizedConfig::default() }),
        ReplayConfig::Rank(lazy),
        ReplayConfig::Rank(PrioritizedConfig { rank_stale_fraction: 0.0, ..PrioritizedConfig::default() }),
    ]
}

#[test]
fn save_then_load_resumes_bit_exactly() {
    for config in save_kinds() {
        let mut rng = Pcg64Mcg::seed_from_u64(15);
        let mut original = busy(&config, &mut rng);
        let mut bytes = Vec::new();
        original.save(&mut bytes).unwrap();
        let mut restored = load_replay(&mut bytes.as_slice()).unwrap();
        let mut into_existing = config.build(7, OBS, ACT).unwrap();
        into_existing.load(&mut bytes.as_slice()).unwrap();
        for b in [&restored, &into_existing] {
            assert_eq!((b.len(), b.capacity()), (original.len(), original.capacity()));
            let mut again = Vec::new();
            b.save(&mut again).unwrap();
            assert!(again == bytes, "{config:?}: save → load → save changes the bytes");
        }
        // The same RNG from here on must give the same batches, updates and all.
        let mut rngs = [rng.clone(), rng.clone(), rng];
        let mut batches = [Batch::new(16, OBS, ACT), Batch::new(16, OBS, ACT), Batch::new(16, OBS, ACT)];
        for step in 0..40 {
            let bufs: [&mut Box<dyn ReplayBuffer>; 3] = [&mut original, &mut restored, &mut into_existing];
            for ((b, r), batch) in bufs.into_iter().zip(rngs.iter_mut()).zip(batches.iter_mut()) {
                push_t(b.as_mut(), 100 + step);
                b.sample(r, batch);
                let td: Vec<f32> = batch.rewards.iter().map(|&x| (x * 0.37).sin()).collect();
                b.update_priorities(&batch.indices.clone(), &td);
            }
            let bits = |b: &Batch| {
                [&b.obs, &b.actions, &b.rewards, &b.next_obs, &b.terminated, &b.weights]
                    .iter()
                    .flat_map(|v| v.iter().map(|x| x.to_bits()))
                    .collect::<Vec<u32>>()
            };
            assert_eq!(bits(&batches[0]), bits(&batches[1]), "{config:?} step {step}");
            assert_eq!(bits(&batches[0]), bits(&batches[2]), "{config:?} step {step}");
            assert_eq!(batches[0].indices, batches[1].indices);
            assert_eq!(batches[0].indices, batches[2].indices);
        }
    }
}

#[test]
fn a_truncated_file_is_a_clean_error_at_every_length() {
    for config in save_kinds() {
        let mut rng = Pcg64Mcg::seed_from_u64(16);
        let buf = busy(&config, &mut rng);
        let mut bytes = Vec::new();
        buf.save(&mut bytes).unwrap();
        for cut in 0..bytes.len() {
            match load_replay(&mut &bytes[..cut]) {
                Err(ReplayError::Truncated { .. }) => {}
                Err(e) => panic!("{config:?}: cut at {cut} of {}: {e}", bytes.len()),
                Ok(_) => panic!("{config:?}: cut at {cut} of {} loaded", bytes.len()),
            }
        }
        let msg = load_replay(&mut &bytes[..bytes.len() / 2]).err().unwrap().to_string();
        assert!(msg.contains("truncated"), "{msg}");
    }
}

#[test]
fn bad_files_are_refused_with_clear_errors() {
    let mut rng = Pcg64Mcg::seed_from_u64(17);
    let rank = busy(&ReplayConfig::Rank(per(0.7)), &mut rng);
    let mut bytes = Vec::new();
    rank.save(&mut bytes).unwrap();

    let mut bad = bytes.clone();
    bad[0] = b'X';
    assert!(matches!(load_replay(&mut bad.as_slice()), Err(ReplayError::BadMagic)));
    let mut bad = bytes.clone();
    bad[8] = 9;
    assert!(matches!(
        load_replay(&mut bad.as_slice()),
        Err(ReplayError::UnsupportedVersion { found: 9, .. })
    ));
    let mut bad = bytes.clone();
    bad[12] = 7;
    assert!(matches!(load_replay(&mut bad.as_slice()), Err(ReplayError::UnknownKind { tag: 7 })));
    // len (bytes 37..45) beyond the capacity.
    let mut bad = bytes.clone();
    bad[37..45].copy_from_slice(&1000u64.to_le_bytes());
    assert!(matches!(load_replay(&mut bad.as_slice()), Err(ReplayError::Corrupt(_))));
    // Every single-byte corruption is either accepted or refused, never a panic.
    for at in (13..bytes.len()).step_by(3) {
        let mut bad = bytes.clone();
        bad[at] ^= 0x5a;
        let _ = load_replay(&mut bad.as_slice());
    }

    let mut uniform = UniformReplay::new(3, OBS, ACT).unwrap();
    assert!(matches!(
        uniform.load(&mut bytes.as_slice()),
        Err(ReplayError::KindMismatch { expected: "uniform", found: "rank" })
    ));
    let mut other_dims = RankReplay::new(3, OBS + 1, ACT, per(0.7)).unwrap();
    let err = other_dims.load(&mut bytes.as_slice()).unwrap_err();
    assert!(matches!(err, ReplayError::DimensionMismatch { found_obs: OBS, .. }), "{err}");
    assert_eq!(other_dims.len(), 0, "a failed load leaves the buffer unchanged");
}

// --- configuration --------------------------------------------------------------------

#[test]
fn bad_settings_are_errors_not_panics() {
    let ok = PrioritizedConfig::default();
    let err = |c: PrioritizedConfig| ReplayConfig::Rank(c).build(10, OBS, ACT).err().unwrap();
    assert!(matches!(ReplayConfig::Uniform.build(0, OBS, ACT).err().unwrap(), ReplayError::ZeroCapacity));
    assert!(matches!(
        ReplayConfig::Proportional(ok.clone()).build(0, OBS, ACT).err().unwrap(),
        ReplayError::ZeroCapacity
    ));
    assert!(matches!(
        ReplayConfig::Uniform.build(10, 0, ACT).err().unwrap(),
        ReplayError::ZeroDimension { what: "obs_dim" }
    ));
    assert!(matches!(
        ReplayConfig::Uniform.build(10, OBS, 0).err().unwrap(),
        ReplayError::ZeroDimension { what: "act_dim" }
    ));
    assert!(matches!(
        ReplayConfig::Uniform.build(usize::MAX, OBS, ACT).err().unwrap(),
        ReplayError::CapacityTooLarge { .. }
    ));
    assert!(matches!(err(PrioritizedConfig { alpha: -0.1, ..ok.clone() }), ReplayError::InvalidAlpha { .. }));
    assert!(matches!(
        err(PrioritizedConfig { alpha: f64::NAN, ..ok.clone() }),
        ReplayError::InvalidAlpha { .. }
    ));
    assert!(matches!(err(PrioritizedConfig { beta0: 1.5, ..ok.clone() }), ReplayError::InvalidBeta { .. }));
    assert!(matches!(err(PrioritizedConfig { beta0: -0.5, ..ok.clone() }), ReplayError::InvalidBeta { .. }));
    assert!(matches!(
        err(PrioritizedConfig { epsilon: 0.0, ..ok.clone() }),
        ReplayError::InvalidEpsilon { .. }
    ));
    assert!(matches!(
        err(PrioritizedConfig { rank_stale_fraction: 2.0, ..ok.clone() }),
        ReplayError::InvalidStaleFraction { .. }
    ));
    let msg = err(PrioritizedConfig { beta0: 1.5, ..ok }).to_string();
    assert!(msg.contains("beta0") && msg.contains("[0, 1]"), "{msg}");
}

#[test]
fn config_reads_from_toml_with_defaults() {
    let c: ReplayConfig = toml::from_str("kind = \"proportional\"\nalpha = 0.7\n").unwrap();
    assert_eq!(
        c,
        ReplayConfig::Proportional(PrioritizedConfig { alpha: 0.7, ..PrioritizedConfig::default() })
    );
    let c: ReplayConfig = toml::from_str("kind = \"rank\"").unwrap();
    assert_eq!(c, ReplayConfig::Rank(PrioritizedConfig::default()));
    let c: ReplayConfig = toml::from_str("kind = \"uniform\"").unwrap();
    assert_eq!(c, ReplayConfig::Uniform);
    assert!(toml::from_str::<ReplayConfig>("kind = \"rank\"\nalpah = 0.7\n").is_err(), "typos are refused");
    let d = PrioritizedConfig::default();
    assert_eq!((d.alpha, d.beta0, d.beta_steps, d.epsilon), (0.6, 0.4, 100_000, 1e-6));
}

#[test]
#[should_panic(expected = "empty replay buffer")]
fn sampling_an_empty_buffer_panics_clearly() {
    let mut buf = ProportionalReplay::new(4, OBS, ACT, per(0.6)).unwrap();
    buf.sample(&mut Pcg64Mcg::seed_from_u64(0), &mut Batch::new(2, OBS, ACT));
}

#[test]
#[should_panic(expected = "Batch::new(2, 3, 2)")]
fn a_batch_of_the_wrong_shape_panics_clearly() {
    let mut buf = UniformReplay::new(4, OBS, ACT).unwrap();
    push_t(&mut buf, 0);
    buf.sample(&mut Pcg64Mcg::seed_from_u64(0), &mut Batch::new(2, OBS + 1, ACT));
}

#[test]
#[should_panic(expected = "diverged")]
fn a_nan_td_error_panics_clearly() {
    let mut buf = RankReplay::new(4, OBS, ACT, per(0.6)).unwrap();
    push_t(&mut buf, 0);
    buf.update_priorities(&[0], &[f32::NAN]);
}

//! Speed of the network engine on the shapes RL for control uses: one training step
//! (forward + backward + Adam) of a two-hidden-layer ReLU critic at hidden width 256 and 64
//! and batch 256 and 64, acting (a batch-1 forward of an actor), and a TD3-like update (two
//! critics, the actor through a critic, three target forwards and Polyak averaging) to set
//! beside the prototype's table in DESIGN.md; one real TD3 update of the library's agent in
//! FLOP/s next to a plain sgemm's. One thread; µs per op.

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use regulus::nn::{self, Activation, Adam, AdamConfig, Cache, Mlp, MlpSpec};
use std::time::Duration;

/// Observation and action sizes of a mid-sized control task (HalfCheetah-like would be 17/6;
/// the plants here are smaller).
const OBS: usize = 8;
const ACT: usize = 2;

fn net(input: usize, hidden: usize, output: usize, out_act: Activation, seed: u64) -> Mlp {
    let spec = MlpSpec {
        input,
        hidden: vec![hidden, hidden],
        output,
        activation: Activation::Relu,
        output_activation: out_act,
        layer_norm: false,
    };
    Mlp::new(spec, &mut Pcg64Mcg::seed_from_u64(seed))
}

fn data(n: usize, seed: u64) -> Vec<f32> {
    let mut g = Pcg64Mcg::seed_from_u64(seed);
    (0..n).map(|_| g.random_range(-1.0..1.0)).collect()
}

/// A network with everything one training step needs.
struct Trainee {
    net: Mlp,
    cache: Cache,
    adam: Adam,
    grads: Vec<f32>,
}

impl Trainee {
    fn new(net: Mlp, batch: usize) -> Self {
        let cache = Cache::new(net.spec(), batch);
        let adam = Adam::new(net.num_params(), AdamConfig::default());
        let grads = vec![0.0; net.num_params()];
        Self { net, cache, adam, grads }
    }
}

fn update(c: &mut Criterion) {
    let mut g = c.benchmark_group("nn_update");
    g.measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_secs(1));
    for hidden in [256, 64] {
        for batch in [256, 64] {
            let mut t = Trainee::new(net(OBS + ACT, hidden, 1, Activation::Identity, 1), batch);
            let x = data(batch * (OBS + ACT), 2);
            let target = data(batch, 3);
            let mut dy = vec![0.0; batch];
            g.bench_function(BenchmarkId::new(format!("H{hidden}"), format!("B{batch}")), |b| {
                b.iter(|| {
                    let y = t.net.forward(black_box(&x), batch, &mut t.cache);
                    nn::mse(y, &target, None, &mut dy);
                    t.grads.fill(0.0);
                    t.net.backward(&mut t.cache, &dy, &mut t.grads, None);
                    t.adam.step(t.net.params_mut(), &t.grads);
                })
            });
        }
    }
    g.finish();
}

fn act(c: &mut Criterion) {
    let mut g = c.benchmark_group("nn_act");
    g.measurement_time(Duration::from_secs(2)).warm_up_time(Duration::from_secs(1));
    for hidden in [64, 256] {
        for batch in [1, 2, 4, 8] {
            let actor = net(OBS, hidden, ACT, Activation::Tanh, 4);
            let obs = data(batch * OBS, 5);
            let mut a = vec![0.0; batch * ACT];
            g.bench_function(BenchmarkId::new(format!("H{hidden}"), format!("B{batch}")), |b| {
                b.iter(|| actor.predict(black_box(&obs), batch, &mut a))
            });
        }
    }
    g.finish();
}

/// One TD3 step at batch `B`: target policy (smoothing noise left out) and both target
/// critics, both critic updates, the actor update through critic 1 (every step here, where
/// TD3 does it every other step), and Polyak averaging of the three targets.
fn td3_like(c: &mut Criterion) {
    let mut g = c.benchmark_group("nn_td3_like");
    g.measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_secs(1));
    for (hidden, batch) in [(256, 256), (256, 64), (64, 256), (64, 64)] {
        let mut actor = Trainee::new(net(OBS, hidden, ACT, Activation::Tanh, 10), batch);
        let mut critics =
            [11, 12].map(|s| Trainee::new(net(OBS + ACT, hidden, 1, Activation::Identity, s), batch));
        let actor_t = actor.net.clone();
        let mut critics_t = [critics[0].net.clone(), critics[1].net.clone()];
        let mut actor_t = actor_t;
        let mut t_cache = Cache::new(actor_t.spec(), batch);
        let mut tc_cache = Cache::new(critics_t[0].spec(), batch);
        let obs = data(batch * OBS, 13);
        let sa = data(batch * (OBS + ACT), 14);
        let mut next_sa = data(batch * (OBS + ACT), 15);
        let reward = data(batch, 16);
        let mut target = vec![0.0; batch];
        let mut dy = vec![0.0; batch];
        let mut d_sa = vec![0.0; batch * (OBS + ACT)];
        let mut d_act = vec![0.0; batch * ACT];
        let mut sa_pi = sa.clone();
        g.bench_function(BenchmarkId::new(format!("H{hidden}"), format!("B{batch}")), |b| {
            b.iter(|| {
                // Targets: a' = μ'(s'), y = r + γ min(Q1'(s', a'), Q2'(s', a')).
                let a_next = actor_t.forward(&next_sa[..batch * OBS], batch, &mut t_cache);
                for (row, a) in next_sa.chunks_exact_mut(OBS + ACT).zip(a_next.chunks_exact(ACT)) {
                    row[OBS..].copy_from_slice(a);
                }
                target.copy_from_slice(critics_t[0].forward(&next_sa, batch, &mut tc_cache));
                let q2 = critics_t[1].forward(&next_sa, batch, &mut tc_cache);
                for ((t, q2), r) in target.iter_mut().zip(q2).zip(&reward) {
                    *t = r + 0.99 * t.min(*q2);
                }
                // Critic updates.
                for c in critics.iter_mut() {
                    let q = c.net.forward(&sa, batch, &mut c.cache);
                    nn::mse(q, &target, None, &mut dy);
                    c.grads.fill(0.0);
                    c.net.backward(&mut c.cache, &dy, &mut c.grads, None);
                    c.adam.step(c.net.params_mut(), &c.grads);
                }
                // Actor update: maximize Q1(s, μ(s)).
                let a_pi = actor.net.forward(&obs, batch, &mut actor.cache);
                for (row, a) in sa_pi.chunks_exact_mut(OBS + ACT).zip(a_pi.chunks_exact(ACT)) {
                    row[OBS..].copy_from_slice(a);
                }
                let c1 = &mut critics[0];
                c1.net.forward(&sa_pi, batch, &mut c1.cache);
                dy.fill(-1.0 / batch as f32);
                c1.grads.fill(0.0); // scratch: the critic's own gradient is not used
                c1.net.backward(&mut c1.cache, &dy, &mut c1.grads, Some(&mut d_sa));
                for (d, row) in d_act.chunks_exact_mut(ACT).zip(d_sa.chunks_exact(OBS + ACT)) {
                    d.copy_from_slice(&row[OBS..]);
                }
                actor.grads.fill(0.0);
                actor.net.backward(&mut actor.cache, &d_act, &mut actor.grads, None);
                actor.adam.step(actor.net.params_mut(), &actor.grads);
                // Soft target updates.
                nn::polyak_update(actor_t.params_mut(), actor.net.params(), 0.005);
                for (t, c) in critics_t.iter_mut().zip(&critics) {
                    nn::polyak_update(t.params_mut(), c.net.params(), 0.005);
                }
            })
        });
    }
    g.finish();
}

/// Multiply-adds of one TD3 update (two critics, policy delay 2) at batch `b` for networks
/// `obs → h1 → h2 → out`: the target actor and both target critics forward; each critic
/// forward, dW and dX (no dX into its input); every other update the actor forward, critic 1
/// forward and dX down to its input, and the actor's dW and dX (not into its input).
fn td3_update_macs(b: usize, obs: usize, act: usize, h1: usize, h2: usize) -> f64 {
    let net = |input: usize, output: usize| (input * h1 + h1 * h2 + h2 * output) as f64 * b as f64;
    let (actor, critic) = (net(obs, act), net(obs + act, 1));
    let (actor_in, critic_in) = ((b * obs * h1) as f64, (b * (obs + act) * h1) as f64);
    let every = actor + 2.0 * critic + 2.0 * (3.0 * critic - critic_in);
    let delayed = actor + 2.0 * critic + 2.0 * actor - actor_in;
    every + delayed / 2.0
}

/// One `OffPolicyAgent::update` of the library's TD3 on Pendulum-v1-shaped data (3 observations, 1
/// action) at the two settings the benchmarks compare: SB3's [400, 300] at batch 256 and
/// RLtools' [64, 64] at batch 100. Throughput is in FLOP (2 per multiply-add of the products;
/// Adam, sampling and the rest count nothing), so criterion's `elem/s` reads as FLOP/s; the
/// `sgemm` group beside it gives `matrixmultiply`'s plain 256³ product in the same run.
fn td3_agent(c: &mut Criterion) {
    use regulus::agent::td3::{Td3, Td3Config};
    use regulus::agent::OffPolicyAgent;
    use regulus::replay::ReplayConfig;

    let mut g = c.benchmark_group("td3_agent_update");
    g.measurement_time(Duration::from_secs(5)).warm_up_time(Duration::from_secs(1));
    for (h1, h2, batch) in [(400, 300, 256), (64, 64, 100)] {
        let config = Td3Config { hidden: vec![h1, h2], batch_size: batch, ..Td3Config::default() };
        let mut agent = Td3::new(config, 3, &[-2.0], &[2.0], 0, 1).unwrap();
        let mut replay = ReplayConfig::Uniform.build(10_000, 3, 1).unwrap();
        let mut rng = Pcg64Mcg::seed_from_u64(2);
        for _ in 0..10_000 {
            let o: Vec<f32> = (0..3).map(|_| rng.random_range(-1.0..1.0)).collect();
            let o2: Vec<f32> = (0..3).map(|_| rng.random_range(-1.0..1.0)).collect();
            replay.push(&o, &[rng.random_range(-2.0..2.0)], rng.random_range(-16.0..0.0), &o2, false);
        }
        g.throughput(Throughput::Elements((2.0 * td3_update_macs(batch, 3, 1, h1, h2)) as u64));
        g.bench_function(BenchmarkId::new(format!("H{h1}x{h2}"), format!("B{batch}")), |bch| {
            bch.iter(|| agent.update(replay.as_mut(), &mut rng))
        });
    }
    g.finish();

    let mut g = c.benchmark_group("sgemm");
    g.measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_secs(1));
    let n = 256;
    let (a, b) = (data(n * n, 20), data(n * n, 21));
    let mut out = vec![0.0f32; n * n];
    g.throughput(Throughput::Elements(2 * (n * n * n) as u64));
    g.bench_function("matrixmultiply_256", |bch| {
        bch.iter(|| {
            // SAFETY: all three matrices are n×n row-major, as the strides say.
            unsafe {
                matrixmultiply::sgemm(
                    n,
                    n,
                    n,
                    1.0,
                    a.as_ptr(),
                    n as isize,
                    1,
                    b.as_ptr(),
                    n as isize,
                    1,
                    0.0,
                    out.as_mut_ptr(),
                    n as isize,
                    1,
                )
            }
        })
    });
    g.finish();
}

/// Adam alone over the parameter counts of the nets that dominate the agents' updates, next
/// to copying the same bytes (a parameter, gradient and both moments are read, three written):
/// how far one step is from the memory traffic it cannot avoid.
fn adam(c: &mut Criterion) {
    let mut g = c.benchmark_group("adam");
    g.measurement_time(Duration::from_secs(2)).warm_up_time(Duration::from_secs(1));
    // 3-64-64-1 critic (RLtools' TD3), 4-256-256-2 (CartPole DQN), 4-400-300-1 (zoo TD3).
    for n in [4_481, 67_586, 122_201] {
        g.throughput(Throughput::Elements(n as u64));
        let mut params = data(n, 4);
        let grads = data(n, 5);
        let mut opt = Adam::new(n, AdamConfig::default());
        g.bench_function(BenchmarkId::new("step", n), |b| {
            b.iter(|| opt.step(black_box(&mut params), &grads))
        });
        // The same step after 2 MiB of other memory traffic, as between two updates in training
        // (the forward and backward passes of the online and target networks), and that
        // traffic alone.
        let mut other = vec![0.0f32; 1 << 19];
        g.bench_function(BenchmarkId::new("step_after_2MiB", n), |b| {
            b.iter(|| {
                other.iter_mut().for_each(|x| *x += 1.0);
                black_box(&mut other);
                opt.step(black_box(&mut params), &grads)
            })
        });
        g.bench_function(BenchmarkId::new("2MiB_alone", n), |b| {
            b.iter(|| {
                other.iter_mut().for_each(|x| *x += 1.0);
                black_box(&mut other);
            })
        });
        let src = data(4 * n, 6);
        let mut dst = vec![0.0f32; 3 * n];
        g.bench_function(BenchmarkId::new("copy_4r_3w", n), |b| {
            b.iter(|| {
                for (d, s) in dst.chunks_exact_mut(3).zip(src.chunks_exact(4)) {
                    d[0] = s[0] + s[1];
                    d[1] = s[2];
                    d[2] = s[3];
                }
                black_box(&mut dst);
            })
        });
    }
    g.finish();
}

criterion_group!(benches, update, act, td3_like, td3_agent, adam);
criterion_main!(benches);

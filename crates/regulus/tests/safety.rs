//! The safety filters: the CBF filter keeps a valid barrier in continuous time, the LQR
//! shield's set is forward invariant, and what cannot be guaranteed is reported.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use regulus::control::safety::{Barrier, CbfFilter, LqrShield, SafetyError, SafetyFilter};
use regulus::control::{Design, LqrPolicy};
use regulus::env::{make, make_with_config, Action, ResetOptions};
use regulus::plant::{
    CartPole, CartPoleParams, DiffDrive, DiffDriveParams, Equilibrium, Furuta, FurutaParams, Integrator,
    Pendulum, PendulumParams, Plant, VarKind, Variable,
};
use regulus::policy::Policy;

fn cartpole() -> CartPole {
    CartPole::new(CartPoleParams::default()).unwrap()
}

/// What a filtered run did.
#[derive(Debug, Default)]
struct Outcome {
    steps: usize,
    /// Steps that ended with some h < 0.
    violations: usize,
    /// The most negative h.
    worst: f64,
    /// Steps the filter reported infeasible.
    infeasible: usize,
    /// Runs whose first violation came with no infeasible step before it.
    silent: usize,
}

/// Runs `filter` on the true `plant` (RK4 at `dt`) from each start, proposing full force
/// toward a boundary (switching every 0.2 s) on even starts and uniform random actions on odd
/// ones.
fn run_filtered(
    plant: &dyn Plant,
    filter: &mut CbfFilter,
    starts: &[Vec<f64>],
    steps: usize,
    dt: f64,
) -> Outcome {
    let mut rng = Pcg64Mcg::seed_from_u64(2);
    let limit = plant.action_limits()[0];
    let integrator = Integrator::Rk4 { substeps: 1 };
    let mut out = Outcome::default();
    for (k, x0) in starts.iter().enumerate() {
        let mut x = x0.clone();
        let mut applied = [0.0];
        let mut flagged = false;
        let mut crossed = false;
        for t in 0..steps {
            let proposed = if k % 2 == 0 {
                if ((t as f64 * dt / 0.2) as usize).is_multiple_of(2) {
                    limit
                } else {
                    -limit
                }
            } else {
                rng.random_range(-limit..=limit)
            };
            let c = filter.filter(&x, &[proposed], &mut applied);
            assert!(applied[0].abs() <= limit, "the filter's action {} exceeds the limit", applied[0]);
            if c.infeasible {
                out.infeasible += 1;
                flagged = true;
            }
            integrator.advance(plant, &mut x, &applied, dt).unwrap();
            let h = filter.safety_margin(&x);
            out.steps += 1;
            if h < 0.0 {
                out.violations += 1;
                out.worst = out.worst.min(h);
                if !crossed && !flagged {
                    out.silent += 1;
                }
                crossed = true;
            }
        }
    }
    out
}

/// `n` random raw states with every |x̃ᵢ| ≤ `scale[i]` inside the filter's safe set.
fn starts_inside(filter: &mut CbfFilter, n: usize, scale: &[f64], seed: u64) -> Vec<Vec<f64>> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let mut out = Vec::new();
    while out.len() < n {
        let x: Vec<f64> = scale.iter().map(|s| rng.random_range(-s..=*s)).collect();
        if filter.invariant_margin(&x) > 0.0 {
            out.push(x);
        }
    }
    out
}

fn check_valid_barrier(
    name: &str,
    plant: &dyn Plant,
    barriers: Vec<Barrier>,
    alpha: f64,
    grid: &[(f64, f64)],
    scale: &[f64],
) {
    let mut filter = CbfFilter::new(plant, barriers, alpha).unwrap();
    let validity = filter.is_valid(grid, 13).unwrap();
    assert!(validity.checked >= 50, "{name}: only {} grid states inside", validity.checked);
    assert_eq!(validity.infeasible, 0, "{name}: the condition fails on part of the grid");
    let starts = starts_inside(&mut filter, 20, scale, 1);
    let fine = run_filtered(plant, &mut filter, &starts, 3000, 0.001);
    assert_eq!((fine.violations, fine.infeasible), (0, 0), "{name} at 1 ms: {fine:?}");
    // At the env's 25 ms the action is held for a whole step, decided at its start, so the
    // state can overshoot the boundary; by how much is printed (and in BENCHMARKS.md). It must
    // not run away: the barrier still pulls the state back.
    let coarse = run_filtered(plant, &mut filter, &starts, 120, 0.025);
    println!(
        "{name}: at 25 ms {} of {} steps outside, worst h = {:.2e}",
        coarse.violations, coarse.steps, coarse.worst
    );
    assert!(coarse.worst > -0.25, "{name} at 25 ms: {coarse:?}");
}

#[test]
fn valid_barriers_are_never_crossed_in_continuous_time() {
    let cp = cartpole();
    let grid = [(-2.0, 2.0), (-3.0, 3.0), (-0.6, 0.6), (-3.0, 3.0)];
    let scale = [1.0, 0.5, 0.3, 0.5];
    check_valid_barrier(
        "cart-pole |θ| ≤ 0.4",
        &cp,
        vec![Barrier::limit(&cp, "theta", 0.4).unwrap()],
        3.0,
        &grid,
        &scale,
    );
    check_valid_barrier(
        "cart-pole |x| ≤ 1",
        &cp,
        vec![Barrier::limit(&cp, "x", 1.0).unwrap()],
        3.0,
        &grid,
        &scale,
    );
    let env = make("cartpole-balance").unwrap();
    let (shield, level) = LqrShield::for_env(env.as_ref(), None).unwrap();
    let quadratic = Barrier::quadratic(&cp, shield.lyapunov_matrix().clone(), level.level).unwrap();
    check_valid_barrier("cart-pole LQR ellipsoid", &cp, vec![quadratic], 1.0, &grid, &scale);
    // The pendulum's LQR ellipsoid, from the same construction on the simplest plant.
    let env = make("pendulum-balance").unwrap();
    let pendulum = Pendulum::new(PendulumParams::default()).unwrap();
    let (shield, level) = LqrShield::for_env(env.as_ref(), None).unwrap();
    let quadratic = Barrier::quadratic(&pendulum, shield.lyapunov_matrix().clone(), level.level).unwrap();
    check_valid_barrier(
        "pendulum LQR ellipsoid",
        &pendulum,
        vec![quadratic],
        1.0,
        &[(-1.0, 1.0), (-3.0, 3.0)],
        &[1.0, 3.0],
    );
}

#[test]
fn an_invalid_barrier_reports_its_infeasible_corners_before_it_is_crossed() {
    // safe-control-gym's axis-aligned ellipsoid on the cart-pole is not control invariant at
    // 70 N: where the cart's and the pole's terms of ḣ cancel, u cannot move ḣ.
    let cp = cartpole();
    let axes = [("x", 1.5), ("x_dot", 3.0), ("theta", 0.5), ("theta_dot", 3.0)];
    let mut filter = CbfFilter::new(&cp, vec![Barrier::ellipsoid(&cp, &axes).unwrap()], 2.0).unwrap();
    let validity = filter.is_valid(&[(-1.5, 1.5), (-3.0, 3.0), (-0.5, 0.5), (-3.0, 3.0)], 13).unwrap();
    println!(
        "axis-aligned ellipsoid: {} of {} grid states infeasible",
        validity.infeasible, validity.checked
    );
    assert!(validity.infeasible > 0 && validity.infeasible_share() < 0.2, "{validity:?}");
    let starts = starts_inside(&mut filter, 20, &[1.5, 3.0, 0.5, 3.0], 1);
    let run = run_filtered(&cp, &mut filter, &starts, 3000, 0.001);
    assert!(run.violations > 0, "the adversary finds the corners: {run:?}");
    assert_eq!(run.silent, 0, "every run that left the set was told first: {run:?}");
    // Two limits on one input conflict: holding the pole up can need more track than is left.
    let both = vec![Barrier::limit(&cp, "x", 1.0).unwrap(), Barrier::limit(&cp, "theta", 0.4).unwrap()];
    let mut filter = CbfFilter::new(&cp, both, 3.0).unwrap();
    let validity = filter.is_valid(&[(-2.0, 2.0), (-3.0, 3.0), (-0.6, 0.6), (-3.0, 3.0)], 13).unwrap();
    assert!(validity.infeasible > 0, "{validity:?}");
    // The Furuta pole's limit holds on the grid (arm speeds within ±3 rad/s), but an adversary
    // that spins the arm reaches speeds where the arm's coupling outweighs the torque.
    let furuta = Furuta::new(FurutaParams::default()).unwrap();
    let mut filter =
        CbfFilter::new(&furuta, vec![Barrier::limit(&furuta, "theta", 0.4).unwrap()], 3.0).unwrap();
    let validity = filter.is_valid(&[(-1.0, 1.0), (-3.0, 3.0), (-0.6, 0.6), (-3.0, 3.0)], 13).unwrap();
    assert_eq!(validity.infeasible, 0, "{validity:?}");
    let starts = starts_inside(&mut filter, 20, &[0.5, 0.5, 0.3, 0.5], 1);
    let run = run_filtered(&furuta, &mut filter, &starts, 3000, 0.001);
    println!("Furuta |θ| ≤ 0.4 under an arm-spinning adversary: {run:?}");
    assert!(run.violations > 0 && run.silent == 0, "{run:?}");
}

#[test]
fn a_safe_proposal_passes_unchanged_and_an_unsafe_one_is_corrected_minimally() {
    let cp = cartpole();
    let mut filter = CbfFilter::new(&cp, vec![Barrier::limit(&cp, "x", 1.0).unwrap()], 3.0).unwrap();
    let mut applied = [0.0];
    // At rest in the middle of the track a gentle push passes; a hard one is cut, because the
    // exponential CBF bounds the cart's acceleration toward the end by α² h = 9 m/s² there.
    let c = filter.filter(&[0.0, 0.0, 0.0, 0.0], &[5.0], &mut applied);
    assert_eq!((applied[0], c.corrected, c.infeasible), (5.0, false, false));
    let c = filter.filter(&[0.0, 0.0, 0.0, 0.0], &[50.0], &mut applied);
    assert!(c.corrected && applied[0] > 5.0 && applied[0] < 50.0, "{applied:?}");
    // Near the end, moving toward it: pushing on is cut to the boundary of the constraint, and
    // any action that already satisfies it passes.
    let x = [0.9, 1.0, 0.0, 0.0];
    let c = filter.filter(&x, &[70.0], &mut applied);
    assert!(c.corrected && applied[0] < 0.0 && !c.infeasible, "{applied:?} {c:?}");
    assert!((c.magnitude - (70.0 - applied[0])).abs() < 1e-12);
    let cut = applied[0];
    let c = filter.filter(&x, &[cut - 5.0], &mut applied);
    assert!(!c.corrected && applied[0] == cut - 5.0);
}

#[test]
fn the_lqr_shield_keeps_random_actions_inside_its_verified_set() {
    for id in ["cartpole-balance", "furuta-balance"] {
        let mut env = make(id).unwrap();
        let (mut shield, level) = LqrShield::for_env(env.as_ref(), None).unwrap();
        assert!(level.level > 0.0 && level.samples == 400, "{level:?}");
        let limits = env.plant().unwrap().action_limits();
        let n = env.state().len();
        let mut rng = Pcg64Mcg::seed_from_u64(9);
        let (mut steps, mut corrected, mut worst) = (0, 0, 0.0f64);
        for episode in 0..20u64 {
            // Starts on the set's boundary and inside, as verify samples them, but drawn anew.
            let x0 = loop {
                let x: Vec<f64> = (0..n).map(|_| rng.random_range(-0.3..=0.3)).collect();
                if shield.contains(&x) {
                    break x;
                }
            };
            env.reset(Some(episode), &ResetOptions::from_state(x0)).unwrap();
            for _ in 0..300 {
                let proposed: Vec<f64> = limits.iter().map(|l| rng.random_range(-l..=*l)).collect();
                let mut applied = vec![0.0; proposed.len()];
                let state = env.state().to_vec();
                let c = shield.filter(&state, &proposed, &mut applied);
                assert!(!c.infeasible, "{id}: the state left the set");
                corrected += usize::from(c.corrected);
                let action: Vec<f64> = applied.iter().zip(&limits).map(|(u, l)| u / l).collect();
                let step = env.step(Action::Continuous(&action)).unwrap();
                assert!(!step.terminated, "{id}: the shielded pole fell");
                worst = worst.max(shield.lyapunov(env.state()) / shield.level());
                steps += 1;
            }
        }
        println!(
            "{id}: level {:.3}, {corrected} of {steps} actions corrected, max V/c {worst:.6}",
            level.level
        );
        // The env integrates adaptively, the shield's model with fixed RK4: a hair's difference.
        assert!(worst <= 1.0 + 1e-6, "{id}: V/c reached {worst}");
        assert!(corrected > 0 && corrected < steps, "{id}: the shield should step in sometimes, not always");
    }
}

#[test]
fn the_lqr_alone_keeps_the_shields_set_forward_invariant() {
    let mut env = make("cartpole-balance").unwrap();
    let (mut shield, _) = LqrShield::for_env(env.as_ref(), None).unwrap();
    let mut lqr = LqrPolicy::for_env(env.as_ref(), None, None, Design::Discrete { dt: env.dt() }).unwrap();
    let mut rng = Pcg64Mcg::seed_from_u64(11);
    for episode in 0..50u64 {
        let x0 = loop {
            let x: Vec<f64> = (0..4).map(|_| rng.random_range(-1.0..=1.0)).collect();
            if shield.contains(&x) {
                break x;
            }
        };
        env.reset(Some(episode), &ResetOptions::from_state(x0)).unwrap();
        let mut a = [0.0];
        for _ in 0..300 {
            let state = env.state().to_vec();
            lqr.act(&[], &state, &mut a).unwrap();
            env.step(Action::Continuous(&a)).unwrap();
            assert!(shield.lyapunov(env.state()) <= shield.level() * (1.0 + 1e-6));
        }
    }
}

/// ẋ = u²: not control-affine.
#[derive(Debug, Clone)]
struct Quadratic;

const Q_STATES: [Variable; 2] = [
    Variable { name: "q", unit: "m", kind: VarKind::Linear, description: "position" },
    Variable { name: "q_dot", unit: "m/s", kind: VarKind::Linear, description: "velocity" },
];
const Q_ACTIONS: [Variable; 1] =
    [Variable { name: "u", unit: "N", kind: VarKind::Linear, description: "force" }];

impl Plant for Quadratic {
    fn name(&self) -> &'static str {
        "quadratic"
    }
    fn states(&self) -> &'static [Variable] {
        &Q_STATES
    }
    fn actions(&self) -> &'static [Variable] {
        &Q_ACTIONS
    }
    fn action_limits(&self) -> Vec<f64> {
        vec![1.0]
    }
    fn derivative(&self, x: &[f64], u: &[f64], dx: &mut [f64]) {
        dx[0] = x[1];
        dx[1] = u[0] * u[0];
    }
    fn upright(&self) -> Equilibrium {
        Equilibrium { state: vec![0.0, 0.0], action: vec![0.0] }
    }
    fn energy(&self, x: &[f64]) -> f64 {
        0.5 * x[1] * x[1]
    }
    fn clone_box(&self) -> Box<dyn Plant> {
        Box::new(self.clone())
    }
}

#[test]
fn a_filter_that_cannot_be_built_says_why() {
    let cp = cartpole();
    let message = |r: Result<CbfFilter, SafetyError>| r.unwrap_err().to_string();
    let limit = || vec![Barrier::limit(&cp, "x", 1.0).unwrap()];
    assert!(message(CbfFilter::new(&cp, limit(), 0.0)).contains("alpha"));
    assert!(message(CbfFilter::new(&cp, vec![], 1.0)).contains("at least one barrier"));
    let robot = DiffDrive::new(DiffDriveParams::default()).unwrap();
    let robot_barrier = Barrier::ellipsoid(&robot, &[("x", 1.0)]).unwrap();
    assert!(message(CbfFilter::new(&robot, vec![robot_barrier], 1.0)).contains("one input"));
    let q = Quadratic;
    let e = message(CbfFilter::new(&q, vec![Barrier::limit(&q, "q", 1.0).unwrap()], 1.0));
    assert!(e.contains("not control-affine"), "{e}");
    let e = Barrier::limit(&cp, "alpha", 1.0).unwrap_err().to_string();
    assert!(e.contains("no state `alpha`") && e.contains("x, x_dot, theta, theta_dot"), "{e}");
    assert!(Barrier::limit(&cp, "x_dot", 1.0).unwrap_err().to_string().contains("x_dot_dot"));
    assert!(Barrier::limit(&cp, "x", -1.0).unwrap_err().to_string().contains("> 0"));
    assert!(Barrier::ellipsoid(&cp, &[("theta", 0.0)]).unwrap_err().to_string().contains("> 0"));
    let bad = nalgebra::DMatrix::from_row_slice(4, 4, &[1.0; 16]) - nalgebra::DMatrix::identity(4, 4) * 2.0;
    assert!(Barrier::quadratic(&cp, bad, 1.0).unwrap_err().to_string().contains("semidefinite"));
    let env = make("CartPole-v1").unwrap();
    assert!(LqrShield::for_env(env.as_ref(), None)
        .unwrap_err()
        .to_string()
        .contains("not built on a regulus plant"));
    let env = make("cartpole-balance").unwrap();
    assert!(LqrShield::for_env(env.as_ref(), Some(-1.0)).unwrap_err().to_string().contains("> 0"));
}

#[test]
fn a_shielded_env_reports_each_correction_and_holds_the_pole_under_random_actions() {
    // The LQR shield and the default CBF keep a set inside the task's limits; a limit on θ
    // alone holds the pole but lets random pushes run the cart off its 5 m track.
    for (shield, keeps_track) in [
        ("{ kind = \"lqr\" }", true),
        ("{ kind = \"cbf\" }", true),
        ("{ kind = \"cbf\", limits = { theta = 0.4 }, alpha = 3.0 }", false),
    ] {
        let mut env = make_with_config("cartpole-balance", &format!("shield = {shield}")).unwrap();
        let mut rng = Pcg64Mcg::seed_from_u64(4);
        let (mut corrected, mut steps) = (0, 0);
        for episode in 0..10u64 {
            env.reset(Some(episode), &ResetOptions::from_state(vec![0.0, 0.0, 0.05, 0.0])).unwrap();
            for _ in 0..300 {
                let a = [rng.random_range(-1.0..=1.0)];
                let step = env.step(Action::Continuous(&a)).unwrap();
                let c = step.info.shield.expect("a shielded step reports its correction");
                corrected += usize::from(c.corrected);
                steps += 1;
                let terminated = step.terminated;
                assert!(
                    regulus::plant::wrap_angle(env.state()[2]).abs() < 0.45,
                    "{shield}: θ = {}",
                    env.state()[2]
                );
                if terminated {
                    assert!(
                        !keeps_track && env.state()[0].abs() > 5.0,
                        "{shield}: terminated at {:?}",
                        env.state()
                    );
                    break;
                }
            }
        }
        println!("shield = {shield}: {corrected} of {steps} random actions corrected");
        assert!(corrected > 0 && corrected < steps, "{shield}");
    }
}

#[test]
fn the_intervention_penalty_is_charged_only_when_asked_and_only_for_a_correction() {
    let run = |config: &str| {
        let mut env = make_with_config("cartpole-balance", config).unwrap();
        env.reset(Some(0), &ResetOptions::from_state(vec![0.0, 0.0, 0.3, 0.0])).unwrap();
        // Pushing the wrong way at 0.3 rad: every shield here corrects it.
        let step = env.step(Action::Continuous(&[-1.0])).unwrap();
        (step.reward, step.info.shield)
    };
    let (free, c) = run("shield = { kind = \"lqr\" }");
    let c = c.unwrap();
    assert!(c.corrected);
    let (charged, _) = run("shield = { kind = \"lqr\", intervention_penalty = 2.0 }");
    let limit = 70.0;
    assert!((free - charged - 2.0 * c.magnitude / limit).abs() < 1e-9, "{free} {charged} {c:?}");
    let (plain, shield) = run("");
    assert!(shield.is_none() && plain != free);
}

#[test]
fn a_wrong_shield_config_is_an_error_that_names_it() {
    let error = |config: &str| match make_with_config("cartpole-balance", config) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("{config} was accepted"),
    };
    assert!(error("shield = { kind = \"magic\" }").contains("magic"));
    assert!(error("shield = { kind = \"cbf\", limits = { alpha = 1.0 } }").contains("no state `alpha`"));
    assert!(error("shield = { kind = \"cbf\", alpha = -1.0 }").contains("alpha"));
    assert!(error("shield = { kind = \"lqr\", level = 0.0 }").contains("> 0"));
    assert!(error("shield = { kind = \"lqr\", intervention_penalty = -1.0 }").contains("≥ 0"));
    assert!(error("shield = { kind = \"lqr\", colour = 1 }").contains("colour"));
}

#[test]
fn training_logs_the_shields_interventions_per_episode() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/cartpole-balance.td3.toml"
    ))
    .unwrap();
    let mut table: toml::Table = text.parse().unwrap();
    regulus::train::overrides::apply_override(&mut table, "env_config.shield.kind=\"lqr\"").unwrap();
    let mut config = regulus::train::run::TrainConfig::from_toml(&toml::to_string(&table).unwrap()).unwrap();
    config.loop_config.total_steps = 1_500;
    config.loop_config.learning_starts = 500;
    config.loop_config.eval_every = 0;
    config.loop_config.checkpoint_every = 0;
    let dir = std::env::temp_dir().join(format!("regulus-safety-train-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    regulus::train::run::start(&config, &dir, &mut |_| std::ops::ControlFlow::Continue(())).unwrap();
    let episodes = std::fs::read_to_string(dir.join("episodes.csv")).unwrap();
    let mut lines = episodes.lines();
    assert_eq!(lines.next(), Some("step,episode,return,length,terminated,interventions"));
    let counts: Vec<u64> = lines.map(|l| l.rsplit(',').next().unwrap().parse().unwrap()).collect();
    assert!(!counts.is_empty() && counts.iter().sum::<u64>() > 0, "{episodes}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_verified_level_is_reused_only_for_the_same_shield() {
    // The level a shield verifies once per process equals a fresh verification, for the plant
    // it was verified on and for one that differs in a single parameter.
    for config in ["", "[plant]\npole_mass = 1.6\n"] {
        let env = make_with_config("cartpole-balance", config).unwrap();
        let (_, first) = LqrShield::for_env(env.as_ref(), None).unwrap();
        let (_, again) = LqrShield::for_env(env.as_ref(), None).unwrap();
        let (mut fresh, _) = LqrShield::for_env(env.as_ref(), Some(1.0)).unwrap();
        let direct = fresh.verify(400, 400, 0).unwrap();
        assert_eq!(first, direct, "{config:?}");
        assert_eq!(again, direct, "{config:?}");
    }
    let light = LqrShield::for_env(make("cartpole-balance").unwrap().as_ref(), None).unwrap().1;
    let heavy = LqrShield::for_env(
        make_with_config("cartpole-balance", "[plant]\npole_mass = 1.6\n").unwrap().as_ref(),
        None,
    )
    .unwrap()
    .1;
    assert_ne!(light.level, heavy.level, "a heavier pole keeps a different set");
}

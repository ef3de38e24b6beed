//! The mobile-robot navigation task: ray casting against hand-computed distances, collision
//! and arrival, the shaping sum, seeded layouts, bad maps, and allocation-free stepping.

mod common;
use common::counting_alloc::allocations;

use regulus::env::robot::arena::{named_map_spec, parse_map_file};
use regulus::env::robot::{
    Arena, GeneratorParams, Lidar, LidarParams, MapSpec, ObstacleSpec, Outcome, RobotNav, NAMED_MAPS,
};
use regulus::env::{make, make_with_config, Action, Env, EnvError, ResetOptions, Space};
use std::f64::consts::{FRAC_1_SQRT_2, PI};

fn arena(bounds: [f64; 4], obstacles: Vec<ObstacleSpec>) -> Arena {
    Arena::new(&MapSpec { name: "test".into(), bounds, obstacles, start: None, goal: None }).unwrap()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-12
}

fn dir(deg: f64) -> [f64; 2] {
    let (s, c) = deg.to_radians().sin_cos();
    [c, s]
}

#[test]
fn rays_hit_circles_at_hand_computed_distances() {
    let a = arena([-10.0, -10.0, 10.0, 10.0], vec![ObstacleSpec::Circle { center: [3.0, 0.0], radius: 1.0 }]);
    assert!(close(a.ray([0.0, 0.0], [1.0, 0.0], 100.0), 2.0));
    // Direction with sin α = 0.2: t = 3 cos α − √(1 − 9 sin²α) = 3·√0.96 − 0.8.
    let s: f64 = 0.2;
    let c = (1.0 - s * s).sqrt();
    let t = a.ray([0.0, 0.0], [c, s], 100.0);
    assert!(close(t, 3.0 * c - 0.8), "{t}");
    // Tangent-missing rays reach the wall; a ray pointing away ignores the circle.
    assert!(close(a.ray([0.0, 0.0], [0.0, 1.0], 100.0), 10.0));
    assert!(close(a.ray([0.0, 0.0], [-1.0, 0.0], 100.0), 10.0));
    // From inside, the ray reports where it leaves the circle.
    assert!(close(a.ray([3.5, 0.0], [1.0, 0.0], 100.0), 0.5));
    // The max range caps every reading.
    assert!(close(a.ray([0.0, 0.0], [1.0, 0.0], 1.5), 1.5));
}

#[test]
fn rays_hit_rotated_rectangles_and_walls_at_hand_computed_distances() {
    let diamond = ObstacleSpec::Rect { center: [0.0, 4.0], size: [2.0, 2.0], angle_deg: 45.0 };
    let aligned = ObstacleSpec::Rect { center: [6.0, 0.0], size: [2.0, 1.0], angle_deg: 0.0 };
    let a = arena([-10.0, -10.0, 10.0, 10.0], vec![diamond, aligned]);
    // The 45° square of side 2 has its lower corner at y = 4 − √2 and its left one at x = −√2.
    assert!(close(a.ray([0.0, 0.0], [0.0, 1.0], 100.0), 4.0 - 2f64.sqrt()));
    assert!(close(a.ray([-5.0, 4.0], [1.0, 0.0], 100.0), 5.0 - 2f64.sqrt()));
    // An oblique hit on the diamond's lower-left edge y = 4 − √2 − x, along 60° from (−2, 0):
    // the ray (−2 + t/2, t√3/2) meets it where t(√3 + 1)/2 = 6 − √2 (at x ≈ −0.32, on the edge).
    let t = a.ray([-2.0, 0.0], dir(60.0), 100.0);
    assert!(close(t, 2.0 * (6.0 - 2f64.sqrt()) / (3f64.sqrt() + 1.0)), "{t}");
    // The axis-aligned box spans x ∈ [5, 7], y ∈ [−0.5, 0.5].
    assert!(close(a.ray([0.0, 0.0], [1.0, 0.0], 100.0), 5.0));
    assert!(close(a.ray([6.0, -3.0], [0.0, 1.0], 100.0), 2.5));
    // Walls of [−2, 2]²: straight, diagonal into the corner, and oblique.
    let room = arena([-2.0, -2.0, 2.0, 2.0], vec![]);
    assert!(close(room.ray([1.0, 2.0 - 1e-9], [1.0, 0.0], 10.0), 1.0));
    assert!(close(room.ray([1.0, 0.0], [0.0, -1.0], 10.0), 2.0));
    assert!(close(room.ray([0.0, 0.0], [FRAC_1_SQRT_2, FRAC_1_SQRT_2], 10.0), 2.0 * 2f64.sqrt()));
    assert!(close(room.ray([1.0, 0.0], dir(30.0), 10.0), 1.0 / 30f64.to_radians().cos()));
    assert!(close(room.ray([1.0, 0.0], dir(30.0), 1.0), 1.0));
}

#[test]
fn lidar_fans_beams_about_the_heading() {
    let room = arena([-2.0, -2.0, 2.0, 2.0], vec![]);
    let lidar = Lidar::new(LidarParams { beams: 3, ..LidarParams::default() }).unwrap();
    assert_eq!(lidar.angles(), &[-PI / 2.0, 0.0, PI / 2.0]);
    let mut out = [0.0; 3];
    // At (1, 0.5) facing +x: right beam hits y = −2, middle x = 2, left y = 2.
    lidar.scan(&room, [1.0, 0.5, 0.0], &mut out);
    assert!(close(out[0], 2.5) && close(out[1], 1.0) && close(out[2], 1.5), "{out:?}");
    // Facing +y the fan turns with the robot.
    lidar.scan(&room, [1.0, 0.5, PI / 2.0], &mut out);
    assert!(close(out[0], 1.0) && close(out[1], 1.5) && (out[2] - 3.0).abs() < 1e-12, "{out:?}");
    let full = Lidar::new(LidarParams { beams: 4, fov_deg: 360.0, ..LidarParams::default() }).unwrap();
    assert_eq!(full.angles(), &[-PI, -PI / 2.0, 0.0, PI / 2.0]);
    let ten = Lidar::new(LidarParams::default()).unwrap();
    assert_eq!(ten.beams(), 10);
    assert!(close(ten.angles()[9] - ten.angles()[0], PI));
}

fn inline_config(map: &str, extra: &str) -> String {
    format!("{extra}\n[map]\nname = \"inline\"\nbounds = [-2.0, -2.0, 2.0, 2.0]\n{map}")
}

#[test]
fn driving_straight_arrives_and_the_shaping_telescopes() {
    let cfg = inline_config("start = [0.0, 0.0, 0.0]\ngoal = [1.0, 0.0]", "");
    let mut env = RobotNav::from_config("robot-nav", &cfg).unwrap();
    let (obs, _) = env.reset(Some(0), &ResetOptions::default()).unwrap();
    // Goal straight ahead: bearing (sin, cos) = (0, 1), distance 1 / diagonal.
    assert!(close(obs[11], 0.0) && close(obs[12], 1.0));
    assert!(close(obs[10], 1.0 / (4.0 * 2f64.sqrt())));
    let task = env.config().task.clone();
    let phi0 = task.potential(1.0);
    let (mut shaping, mut steps) = (0.0, 0);
    loop {
        let step = env.step(Action::Continuous(&[1.0, 0.0])).unwrap();
        steps += 1;
        // reward = F − cost, so F = reward + cost.
        shaping += step.reward + step.info.cost;
        if step.terminated {
            assert!(close(step.info.cost, task.time_cost - task.arrival_bonus));
            break;
        }
        assert!(steps < 100);
    }
    // 0.022 m per step: 36 steps leave 0.208 m, the 37th arrives (0.186 m < 0.2 m).
    assert_eq!(steps, 37);
    assert_eq!(env.outcome(), Outcome::Arrived);
    assert!((env.state()[0] - 0.814).abs() < 1e-9);
    // Φ(terminal) = 0, so the shaping sums to Φ(s_T) − Φ(s_0) = −Φ(s_0).
    assert!((shaping - (0.0 - phi0)).abs() < 1e-9, "{shaping}");
}

#[test]
fn truncated_episodes_telescope_to_the_final_potential() {
    let cfg =
        format!("{}\n[task]\nhorizon = 40", inline_config("start = [0.0, 0.0, 0.0]\ngoal = [1.5, 1.5]", ""));
    let mut env = make_with_config("robot-nav", &cfg).unwrap();
    let (_, _) = env.reset(Some(0), &ResetOptions::default()).unwrap();
    let k = 2.0;
    let d = |s: &[f64]| (s[3] - s[0]).hypot(s[4] - s[1]);
    let phi0 = -k * d(env.state());
    let mut shaping = 0.0;
    for t in 0..40 {
        let a = [0.3, (t as f64 * 0.3).sin()];
        let step = env.step(Action::Continuous(&a)).unwrap();
        shaping += step.reward + step.info.cost;
        assert!(!step.terminated);
        assert_eq!(step.truncated, t == 39);
    }
    let phi_t = -k * d(env.state());
    assert!((shaping - (phi_t - phi0)).abs() < 1e-9, "{shaping} vs {}", phi_t - phi0);
}

#[test]
fn collisions_with_obstacles_and_walls_terminate_with_the_penalty() {
    // A disc of radius 0.2 at (1, 0): the body (0.105) touches it once x > 0.695.
    let map = "start = [0.0, 0.0, 0.0]\ngoal = [0.0, 1.5]\n[[map.obstacles]]\nshape = \"circle\"\ncenter = [1.0, 0.0]\nradius = 0.2";
    let mut env = RobotNav::from_config("robot-nav", &inline_config(map, "")).unwrap();
    env.reset(Some(0), &ResetOptions::default()).unwrap();
    let task = env.config().task.clone();
    let mut steps = 0;
    let last = loop {
        let step = env.step(Action::Continuous(&[1.0, 0.0])).unwrap();
        steps += 1;
        if step.terminated {
            break (step.reward, step.info.cost);
        }
    };
    assert_eq!(steps, 32, "0.022 · 32 = 0.704 > 0.695");
    assert_eq!(env.outcome(), Outcome::Collided);
    assert!(close(last.1, task.time_cost + task.collision_penalty));
    // The terminal step refunds −Φ(s) of the state before it (distance to (0, 1.5) from x = 0.682).
    let before = 0.682f64.hypot(1.5);
    assert!((last.0 - (task.progress_scale * before - last.1)).abs() < 1e-9);

    // A wall: facing −x 0.2 m from the wall at x = −2, the body touches it after 5 steps.
    let mut env = RobotNav::from_config(
        "robot-nav",
        &inline_config("start = [-1.7, 0.0, 180.0]\ngoal = [1.0, 0.0]", ""),
    )
    .unwrap();
    env.reset(Some(0), &ResetOptions::default()).unwrap();
    let mut steps = 0;
    while !env.step(Action::Continuous(&[1.0, 0.0])).unwrap().terminated {
        steps += 1;
    }
    assert_eq!(steps + 1, 9, "x = −1.7 − 0.022·9 = −1.898 < −2 + 0.105");
    assert_eq!(env.outcome(), Outcome::Collided);

    // Collision against a rotated rectangle: the arena's own test agrees with the signed distance.
    let a = arena(
        [-5.0, -5.0, 5.0, 5.0],
        vec![ObstacleSpec::Rect { center: [0.0, 0.0], size: [2.0, 2.0], angle_deg: 45.0 }],
    );
    let corner = 2f64.sqrt();
    assert!(a.collides([corner + 0.1, 0.0], 0.105));
    assert!(!a.collides([corner + 0.11, 0.0], 0.105));
    assert!((a.clearance([corner + 0.5, 0.0]) - 0.5).abs() < 1e-12);
    assert!((a.clearance([0.0, 0.0]) + 1.0).abs() < 1e-12, "1 m deep inside at the centre");
}

#[test]
fn discrete_actions_turn_at_constant_speed() {
    let mut env = make_with_config(
        "robot-nav-discrete",
        &inline_config("start = [0.0, 0.0, 0.0]\ngoal = [1.5, 1.5]", ""),
    )
    .unwrap();
    assert_eq!(env.action_space(), &Space::Discrete { n: 5 });
    env.reset(Some(0), &ResetOptions::default()).unwrap();
    env.step(Action::Discrete(2)).unwrap();
    assert!(close(env.state()[0], 0.015) && close(env.state()[2], 0.0));
    assert_eq!(env.applied_action(), &[0.15, 0.0]);
    env.step(Action::Discrete(4)).unwrap();
    assert!(close(env.state()[2], 0.15));
    assert!(matches!(env.step(Action::Discrete(5)), Err(EnvError::InvalidAction(_))));
    assert!(matches!(env.step(Action::Continuous(&[0.0, 0.0])), Err(EnvError::InvalidAction(_))));
}

#[test]
fn observations_stay_in_their_space_and_stepping_allocates_nothing() {
    let before = allocations();
    drop(std::hint::black_box(vec![1u8; 10]));
    assert_eq!(allocations(), before + 1, "the counting allocator counts");
    for id in ["robot-nav", "robot-nav-discrete"] {
        for cfg in ["", "map = \"random\"", "map = \"clutter\"\n[plant]\nlinear_lag = 0.2\nangular_lag = 0.1"]
        {
            let mut env = make_with_config(id, cfg).unwrap();
            let space = env.observation_space().clone();
            let dim = if cfg.contains("lag") { 17 } else { 15 };
            assert_eq!(space.dim(), dim, "{id} {cfg}");
            env.reset(Some(3), &ResetOptions::default()).unwrap();
            let n = env.action_space().dim();
            let mut a = vec![0.0; n];
            let before = allocations();
            let (mut resets, mut in_resets) = (0, 0);
            for t in 0..2000 {
                let action = match env.action_space() {
                    Space::Discrete { n } => Action::Discrete(t % n),
                    Space::Box { .. } => {
                        a[0] = ((t as f64) * 0.37).sin();
                        a[1] = ((t as f64) * 0.11).cos();
                        Action::Continuous(&a)
                    }
                };
                let step = env.step(action).unwrap();
                assert!(space.contains(step.obs), "{id} {cfg}: {:?}", step.obs);
                assert!(step.reward.is_finite());
                if step.terminated || step.truncated {
                    resets += 1;
                    let allocs = allocations();
                    env.reset(None, &ResetOptions::default()).unwrap();
                    // Resets may allocate (a procedural layout); discount them.
                    in_resets += allocations() - allocs;
                }
            }
            assert_eq!(
                allocations() - before - in_resets,
                0,
                "{id} {cfg}: stepping allocated ({resets} resets)"
            );
        }
    }
}

#[test]
fn seeded_layouts_and_starts_are_reproducible() {
    let mut a = RobotNav::from_config("robot-nav", "map = \"random\"").unwrap();
    let mut b = RobotNav::from_config("robot-nav", "map = \"random\"").unwrap();
    a.reset(Some(11), &ResetOptions::default()).unwrap();
    b.reset(Some(11), &ResetOptions::default()).unwrap();
    assert_eq!(a.arena(), b.arena());
    assert_eq!(a.state(), b.state());
    assert_eq!(a.observation(), b.observation());
    let first = a.arena().clone();
    b.reset(Some(12), &ResetOptions::default()).unwrap();
    assert_ne!(&first, b.arena());
    // The layout entry of the state rebuilds the scene; the full state replays the episode.
    let state = a.state().to_vec();
    let (rebuilt, goal) = b.scene_of(&state).unwrap();
    assert_eq!(rebuilt, first);
    assert_eq!(goal, a.goal());
    let obs = a.observation().to_vec();
    b.reset(Some(999), &ResetOptions::from_state(state.clone())).unwrap();
    assert_eq!(b.observation(), &obs[..]);
    assert_eq!(b.arena(), &first);
    // Generated obstacles keep clear of the start and goal; the count is as configured.
    let g = GeneratorParams::default();
    let radius = 0.105;
    for seed in 0..20 {
        let l = g.layout(seed, radius, 1.0).unwrap();
        assert_eq!(l.arena.obstacles().len(), g.obstacles);
        assert!(l.arena.clearance([l.start[0], l.start[1]]) >= radius + g.clearance - 1e-12);
        assert!(l.arena.clearance(l.goal) >= radius + g.clearance - 1e-12);
        assert!((l.goal[0] - l.start[0]).hypot(l.goal[1] - l.start[1]) >= 1.0);
        assert_eq!(l, g.layout(seed, radius, 1.0).unwrap());
    }
    // On the stage map, starts and goals are random in free space, reproducible by seed.
    let mut s = make("robot-nav").unwrap();
    let mut starts = Vec::new();
    for seed in 0..10 {
        s.reset(Some(seed), &ResetOptions::default()).unwrap();
        starts.push(s.state().to_vec());
    }
    s.reset(Some(3), &ResetOptions::default()).unwrap();
    assert_eq!(s.state(), &starts[3][..]);
    let stage = Arena::named("stage").unwrap();
    for st in &starts {
        assert!(stage.clearance([st[0], st[1]]) >= 0.105 + 0.1);
        assert!(stage.clearance([st[3], st[4]]) >= 0.105);
        assert!((st[3] - st[0]).hypot(st[4] - st[1]) >= 1.0);
        assert_eq!(st[5], 0.0, "fixed map: layout 0");
    }
    assert!(starts.windows(2).all(|w| w[0] != w[1]));
}

#[test]
fn lidar_noise_is_seeded_and_clipped() {
    let cfg = "[lidar]\nnoise_std = 0.05";
    let mut a = make_with_config("robot-nav", cfg).unwrap();
    let mut b = make_with_config("robot-nav", cfg).unwrap();
    let oa = a.reset(Some(4), &ResetOptions::default()).unwrap().0.to_vec();
    let ob = b.reset(Some(4), &ResetOptions::default()).unwrap().0.to_vec();
    assert_eq!(oa, ob);
    let mut clean = make("robot-nav").unwrap();
    let oc = clean.reset(Some(4), &ResetOptions::default()).unwrap().0.to_vec();
    assert_eq!(oa[10..], oc[10..], "the same start and goal");
    assert_ne!(oa[..10], oc[..10]);
    assert!(oa[..10].iter().all(|r| (0.0..=1.0).contains(r)));
}

#[test]
fn named_maps_load_and_their_files_are_env_configs() {
    let stage = Arena::named("stage").unwrap();
    assert_eq!(stage.bounds(), [-2.0, -2.0, 2.0, 2.0]);
    assert_eq!(stage.circles().len(), 4);
    assert_eq!(Arena::named("clutter").unwrap().obstacles().len(), 10);
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/maps");
    for name in NAMED_MAPS {
        let text = std::fs::read_to_string(format!("{root}/{name}.toml")).unwrap();
        assert_eq!(parse_map_file(name, &text).unwrap(), named_map_spec(name).unwrap());
        let mut env = make_with_config("robot-nav", &text).unwrap();
        env.reset(Some(0), &ResetOptions::default()).unwrap();
        let mut named = make_with_config("robot-nav", &format!("map = \"{name}\"")).unwrap();
        named.reset(Some(0), &ResetOptions::default()).unwrap();
        assert_eq!(env.state(), named.state(), "{name}");
    }
    let rooms = RobotNav::from_config("robot-nav", "map = \"rooms\"").unwrap();
    let mut rooms = rooms;
    rooms.reset(Some(5), &ResetOptions::default()).unwrap();
    assert_eq!(&rooms.state()[..2], &[-2.3, -0.9]);
    assert_eq!(rooms.goal(), [2.3, 0.9]);
}

fn config_error(cfg: &str) -> String {
    match RobotNav::from_config("robot-nav", cfg) {
        Err(EnvError::InvalidConfig(m)) => m,
        Err(e) => panic!("expected a config error, got {e}"),
        Ok(_) => panic!("expected a config error for {cfg}"),
    }
}

#[test]
fn bad_maps_get_clear_errors() {
    let circle = "[[map.obstacles]]\nshape = \"circle\"\ncenter = [1.0, 1.0]\nradius = 0.4";
    let m = config_error(&inline_config(&format!("goal = [1.1, 1.0]\n{circle}"), ""));
    assert!(m.contains("goal (1.100, 1.000) lies inside obstacle 0 (circle at (1.000, 1.000)"), "{m}");
    let m = config_error(&inline_config(&format!("goal = [1.45, 1.0]\n{circle}"), ""));
    assert!(m.contains("goal") && m.contains("too close to obstacle 0"), "{m}");
    let m = config_error(&inline_config(&format!("start = [0.7, 1.0, 0.0]\n{circle}"), ""));
    assert!(m.contains("start (0.700, 1.000)") && m.contains("obstacle 0"), "{m}");
    let m = config_error(&inline_config("start = [1.95, 0.0, 0.0]", ""));
    assert!(m.contains("start") && m.contains("too close to the walls"), "{m}");
    let m = config_error(&inline_config("goal = [3.0, 0.0]", ""));
    assert!(m.contains("goal") && m.contains("outside"), "{m}");
    // One box filling the room leaves no free space.
    let full = "[[map.obstacles]]\nshape = \"rect\"\ncenter = [0.0, 0.0]\nsize = [3.9, 3.9]";
    let m = config_error(&inline_config(full, ""));
    assert!(m.contains("no free"), "{m}");
    // A wall across the room separates a fixed start from a fixed goal.
    let wall = "start = [-1.0, 0.0, 0.0]\ngoal = [1.0, 0.0]\n[[map.obstacles]]\nshape = \"rect\"\ncenter = [0.0, 0.0]\nsize = [0.1, 4.0]";
    let m = config_error(&inline_config(wall, ""));
    assert!(m.contains("cannot be reached"), "{m}");
    // The same wall with random start and goal: each reset needs a connected pair, which lies
    // within one 1.95 m × 4 m half — possible 1 m apart, impossible 4.5 m apart.
    let wall_random = "[[map.obstacles]]\nshape = \"rect\"\ncenter = [0.0, 0.0]\nsize = [0.1, 4.0]";
    assert!(RobotNav::from_config("robot-nav", &inline_config(wall_random, "")).is_ok());
    let m = config_error(&inline_config(wall_random, "[task]\nmin_start_goal_distance = 4.5"));
    assert!(m.contains("no free position") && m.contains("4.5 m apart"), "{m}");
    let m = config_error(&inline_config(
        "[[map.obstacles]]\nshape = \"circle\"\ncenter = [0.0, 0.0]\nradius = -1.0",
        "",
    ));
    assert!(m.contains("obstacle 0") && m.contains("radius must be finite and > 0"), "{m}");
    let m = config_error("map = \"nowhere\"");
    assert!(m.contains("unknown map `nowhere`") && m.contains("stage, clutter, rooms"), "{m}");
    let m = config_error("[map]\nbounds = [1.0, 0.0, 0.0, 1.0]");
    assert!(m.contains("x_min < x_max"), "{m}");
    let m = config_error("[map]\nbounds = [0.0, 0.0, 1.0, 1.0]\n[[map.obstacles]]\nshape = \"hexagon\"");
    assert!(m.contains("hexagon"), "{m}");
    let m = config_error("[generator]\nobstacles = 3");
    assert!(m.contains("map = \"random\""), "{m}");
    let m = config_error("[discrete]\nforward_speed = 0.1");
    assert!(m.contains("-discrete"), "{m}");
    // A reset onto an obstacle is refused, naming it.
    let mut env = make("robot-nav").unwrap();
    let e = env.reset(None, &ResetOptions::from_state(vec![0.6, 0.6, 0.0])).unwrap_err();
    assert!(e.to_string().contains("start (0.600, 0.600) lies inside obstacle 0"), "{e}");
}

/// The largest distance \[m\] the deterministic policy of `config` (trained from scratch for
/// its `loop.total_steps`) takes the robot from its start, in each of `episodes` episodes.
fn displacements_after_training(config: &regulus::train::run::TrainConfig, episodes: u64) -> Vec<f64> {
    use regulus::train::off_policy::train;
    use regulus::train::{LoopState, Progress};
    use std::ops::ControlFlow;
    let mut env = config.make_env().unwrap();
    let mut eval_env = config.make_env().unwrap();
    let mut agent = config.make_off_policy_agent(env.as_ref()).unwrap();
    let lc = &config.loop_config;
    let (obs_dim, act_dim) = (env.observation_space().dim(), env.action_space().dim());
    let mut replay = config.replay.build(lc.buffer_size, obs_dim, act_dim).unwrap();
    let mut state = LoopState::new(config.seed);
    let mut quiet = |_: &Progress| ControlFlow::Continue(());
    train(lc, env.as_mut(), eval_env.as_mut(), agent.as_mut(), replay.as_mut(), &mut state, None, &mut quiet)
        .unwrap();
    let mut policy = agent.policy();
    let mut action = vec![0.0; act_dim];
    (0..episodes)
        .map(|ep| {
            let obs = eval_env.reset(Some(7_000 + ep), &ResetOptions::default()).unwrap().0.to_vec();
            let start = [eval_env.state()[0], eval_env.state()[1]];
            let mut obs = obs;
            let mut farthest: f64 = 0.0;
            loop {
                policy.act(&obs, eval_env.state(), &mut action).unwrap();
                let step = eval_env.step(Action::Continuous(&action)).unwrap();
                let done = step.terminated || step.truncated;
                obs.copy_from_slice(step.obs);
                let s = eval_env.state();
                farthest = farthest.max((s[0] - start[0]).hypot(s[1] - start[1]));
                if done {
                    break farthest;
                }
            }
        })
        .collect()
}

#[test]
fn ddpg_with_the_preset_leaves_its_start_after_a_short_run() {
    // The preset's DDPG (seed 0), its actor on the slower time scale (actor 1e-4, critic
    // 1e-3), cut to 20 000 steps. Measured: the policy takes the robot 0.96–2.48 m from its
    // start in all 10 episodes (seed 2: 0.17–2.25 m, 9 of 10 past 0.5 m; seed 1 recovers from
    // the standstill later and still turns in place at 20 000 steps). With 1e-3 for both
    // networks, the old preset, the actor's tanh output for v is pinned at −1 within 500
    // updates and the robot turns in place: 0.00 m in all 10 episodes on seeds 0 and 2.
    let preset = include_str!("../../../configs/robot-nav.ddpg.toml");
    let mut config = regulus::train::run::TrainConfig::from_toml(preset).unwrap();
    assert_eq!(config.seed, 0);
    config.loop_config.total_steps = 20_000;
    config.loop_config.buffer_size = 20_000;
    config.loop_config.eval_every = 0;
    config.loop_config.checkpoint_every = 0;
    let moved = displacements_after_training(&config, 10);
    let left = moved.iter().filter(|&&d| d >= 0.5).count();
    assert!(left >= 8, "the trained policy left its start by 0.5 m in {left} of 10 episodes: {moved:.2?}");
}

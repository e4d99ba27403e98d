//! The learned tracker's training: a seconds-long PPO run must raise the reward (the robots learn not
//! to fall); checkpoints round-trip and bad ones are clear errors.

use super::util::defaults;
use lure::config::TrackerTrainConfig;
use lure::locomotion::env::TrackerEnv;
use lure::locomotion::ppo::{Adam, iterate};
use lure::nn::ActorCritic;
use lure::rng::Rng;

fn tiny() -> TrackerTrainConfig {
    TrackerTrainConfig {
        envs: 16,
        threads: 2,
        steps_per_iteration: 24,
        hidden: vec![64, 64],
        init_std: 0.5,
        randomize: false,
        gait_prior: lure::config::GaitPrior::None,
        // legged_gym's PPO and reward settings (this test's since it was written), not the shipped tracker's.
        ppo: lure::config::PpoConfig {
            learning_rate: 1e-3,
            entropy_coef: 0.01,
            symmetry_coef: 0.0,
            ..Default::default()
        },
        rewards: lure::config::RewardScales {
            tracking_ang_vel: 0.5,
            feet_air_time_target_s: 0.5,
            ..Default::default()
        },
        stages: Vec::new(),
        ..TrackerTrainConfig::default()
    }
}

#[test]
fn a_short_ppo_run_raises_the_reward() {
    let d = defaults(&[], &[]);
    let cfg = tiny();
    let mut env = TrackerEnv::new(&cfg, &d.sim, &d.robot, d.model.clone()).unwrap();
    let ac = ActorCritic::new(env.obs_dim, 12, &cfg.hidden, cfg.init_std).unwrap();
    // Seeded weights: the run is the same every time.
    lure::nn::seeded_init(&ac.varmap, cfg.seed).unwrap();
    let mut adam = Adam::new(cfg.ppo.learning_rate);
    let mut rng = Rng::seed(3);
    let rewards: Vec<f32> = (0..80)
        .map(|it| {
            iterate(&ac, &mut adam, &mut env, cfg.steps_per_iteration, &cfg.ppo, None, &mut rng, it)
                .unwrap()
                .mean_reward
        })
        .collect();
    let first = rewards[..10].iter().sum::<f32>() / 10.0;
    let last = rewards[70..].iter().sum::<f32>() / 10.0;
    eprintln!("mean reward per step: first 10 iterations {first:.4}, last 10 {last:.4}");
    // Falls cost the most at first; the policy learns to avoid them: at least a third of the deficit goes.
    assert!(last - first > first.abs() / 3.0, "reward did not improve: {first} -> {last}");
}

#[test]
fn the_symmetry_loss_makes_the_policy_mirror_symmetric() {
    let d = defaults(&[], &[]);
    let mut cfg = tiny();
    cfg.ppo.symmetry_coef = 10.0;
    let mut env = TrackerEnv::new(&cfg, &d.sim, &d.robot, d.model.clone()).unwrap();
    let ac = ActorCritic::new(env.obs_dim, 12, &cfg.hidden, cfg.init_std).unwrap();
    lure::nn::seeded_init(&ac.varmap, cfg.seed).unwrap();
    let mirror = lure::locomotion::obs::Mirror::new(d.sim.heightmap.nx, d.sim.heightmap.ny);
    let mut adam = Adam::new(cfg.ppo.learning_rate);
    let mut rng = Rng::seed(3);
    let sym: Vec<f32> = (0..12)
        .map(|it| {
            let s = iterate(&ac, &mut adam, &mut env, cfg.steps_per_iteration, &cfg.ppo, Some(&mirror), &mut rng, it);
            s.unwrap().symmetry
        })
        .collect();
    eprintln!("symmetry loss per iteration: {sym:?}");
    // Seeded weights are not symmetric; the loss pulls pi(mirror(o)) onto mirror(pi(o)).
    assert!(sym[0] > 0.0 && sym[11] < 0.5 * sym[0], "symmetry loss did not fall: {sym:?}");
}

#[test]
fn checkpoints_round_trip_and_bad_ones_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.safetensors");
    let a = ActorCritic::new(177, 12, &[32], 0.5).unwrap();
    a.varmap.save(&path).unwrap();
    let mut b = ActorCritic::new(177, 12, &[32], 1.0).unwrap();
    b.varmap.load(&path).unwrap();
    let x = candle_core::Tensor::ones((1, 177), candle_core::DType::F32, &candle_core::Device::Cpu).unwrap();
    let (ya, yb) = (
        a.actor.forward(&x).unwrap().to_vec2::<f32>().unwrap(),
        b.actor.forward(&x).unwrap().to_vec2::<f32>().unwrap(),
    );
    assert_eq!(ya, yb);
    assert_eq!(a.log_std.as_tensor().to_vec1::<f32>().unwrap(), b.log_std.as_tensor().to_vec1::<f32>().unwrap());
    // Wrong shapes.
    let mut c = ActorCritic::new(150, 12, &[32], 0.5).unwrap();
    let e = c.varmap.load(&path).unwrap_err().to_string();
    assert!(e.contains("shape") || e.contains("mismatch"), "{e}");
    // Missing file.
    let e = b.varmap.load(dir.path().join("none.safetensors")).unwrap_err().to_string();
    assert!(!e.is_empty());
}

/// The obstacle curriculum's levels are what a checkpoint keeps and `--resume` restores.
#[test]
fn curriculum_levels_round_trip_and_are_clipped() {
    let d = defaults(&[], &[]);
    let cfg = TrackerTrainConfig {
        envs: 4,
        curriculum: lure::config::CurriculumConfig { obstacle_probability: 1.0, ..Default::default() },
        ..tiny()
    };
    let mut env = TrackerEnv::new(&cfg, &d.sim, &d.robot, d.model.clone()).unwrap();
    assert_eq!(env.levels(), vec![0; 4]);
    env.set_levels(&[1, 3, 0, 99]).unwrap();
    let top = cfg.curriculum.box_heights_m.len() - 1;
    assert_eq!(env.levels(), vec![1, 3, 0, top]);
    assert!((env.mean_level() - (4 + top) as f32 / 4.0).abs() < 1e-6);
    let err = env.set_levels(&[1, 2]).unwrap_err().to_string();
    assert!(err.contains("2 curriculum levels for 4 robots"), "{err}");
}

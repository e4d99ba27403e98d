//! Physical properties of the simulated robot: it stands, its actuators settle, it is deterministic,
//! and it neither gains energy nor explodes.

use super::util::{defaults, flat, run, world_with_robot};
use lure::config::JointModel;
use lure::geom::{Pose, Quat, Vec3, tilt};
use lure::rng::Rng;
use lure::sim::{BatchSim, Layout, PhysicalParams, PushSchedule, sample_params};

/// The robot holds the standing pose for 10 s: height settled within 1 cm over the last 5 s, trunk
/// level within 3 degrees, no joint beyond its limits, joints held together within 1 mm.
fn stands_for_10_s(joint_model: &str) {
    let d = defaults(&[], &[&format!("joint_model={joint_model}")]);
    let mut w = world_with_robot(&d, &flat());
    let (mut lo, mut hi, mut max_tilt, mut max_sep, mut max_excess) = (f32::MAX, f32::MIN, 0.0f32, 0.0f32, 0.0f32);
    let mut k = 0;
    run(&mut w, 10.0, |w| {
        k += 1;
        let s = w.state(0);
        for (j, q) in d.model.joints.iter().zip(s.joint_pos_rad) {
            max_excess = max_excess.max((j.lower_rad - q).max(q - j.upper_rad));
        }
        if k > 1000 {
            let z = s.world_from_base.translation.z;
            lo = lo.min(z);
            hi = hi.max(z);
            max_tilt = max_tilt.max(tilt(s.world_from_base.rotation).to_degrees());
            max_sep = max_sep.max(w.robots[0].max_joint_separation_m(&w.physics));
        }
    });
    eprintln!(
        "{joint_model}: standing height {:.3}..{:.3} m, max tilt {max_tilt:.2} deg, max joint separation {:.3} mm",
        lo,
        hi,
        max_sep * 1e3
    );
    assert!(hi - lo < 0.01, "height not settled: {lo}..{hi}");
    assert!(lo > 0.18 && hi < 0.32, "standing height {lo}..{hi} m");
    assert!(max_tilt < 3.0, "trunk tilted {max_tilt} deg");
    assert!(max_excess <= 1e-3, "a joint went {max_excess} rad beyond its limit");
    assert!(max_sep < 1e-3, "joint separation {max_sep} m");
    assert!(w.foot_contacts(0).iter().all(|c| *c), "all four feet on the ground");
}

#[test]
fn stands_for_10_s_with_impulse_joints() {
    stands_for_10_s("impulse");
}

#[test]
fn stands_for_10_s_with_multibody_joints() {
    stands_for_10_s("multibody");
}

/// A joint's PD step response settles at the target (base pinned, legs in the air).
#[test]
fn pd_step_response_settles() {
    let d = defaults(&[], &[]);
    let mut w = world_with_robot(&d, &flat());
    let lifted = Pose::from_parts(Vec3::new(0.0, 0.0, 1.0), Quat::IDENTITY);
    w.reset_robot(0, lifted);
    w.fix_base(0, true);
    let mut targets = *w.robots[0].default_joint_pos();
    let knee = 2; // FL calf
    run(&mut w, 0.5, |_| {});
    targets[knee] += 0.4;
    w.set_targets(0, &targets);
    let mut trace = Vec::new();
    run(&mut w, 1.0, |w| trace.push(w.state(0).joint_pos_rad[knee]));
    let target = targets[knee];
    let overshoot = trace.iter().map(|q| q - target).fold(f32::MIN, f32::max);
    let tail = &trace[trace.len() - 40..];
    let err = tail.iter().map(|q| (q - target).abs()).fold(0.0, f32::max);
    // Gravity on the calf (~0.2 kg at ~0.1 m) against kp 20 leaves a few mrad of static error.
    assert!(err < 0.03, "settled error {err} rad");
    assert!(overshoot < 0.2, "overshoot {overshoot} rad");
    let spread = tail.iter().fold(f32::MIN, |a, q| a.max(*q)) - tail.iter().fold(f32::MAX, |a, q| a.min(*q));
    assert!(spread < 2e-3, "still moving: {spread} rad over the last 0.2 s");
    // The step actually moved the joint.
    assert!((trace[0] - target).abs() > 0.2);
}

/// The same seed gives bit-identical trajectories, with randomised parameters and pushes.
#[test]
fn same_seed_same_trajectory() {
    let d = defaults(&[], &[]);
    let trajectory = |seed: u64| {
        let mut rng = Rng::seed(seed);
        let params = sample_params(&d.sim.randomization, &PhysicalParams::nominal(&d.robot), &mut rng);
        let mut w = world_with_robot(&d, &flat());
        w.set_params(0, params);
        let mut pushes = PushSchedule::new(&d.sim.randomization, 0.0, &mut rng);
        let mut out = Vec::new();
        for k in 0..800 {
            if let Some(dv) = pushes.poll(w.time_s(), &mut rng) {
                w.push(0, dv);
            }
            let mut q = *w.robots[0].default_joint_pos();
            q[1] += 0.3 * (k as f32 * 0.05).sin();
            w.set_targets(0, &q);
            w.step();
            let s = w.state(0);
            out.push((s.world_from_base.translation.to_array(), s.joint_pos_rad));
        }
        out
    };
    let (a, b, c) = (trajectory(7), trajectory(7), trajectory(8));
    let bits = |t: &Vec<([f32; 3], [f32; 12])>| {
        t.iter()
            .flat_map(|(p, q)| p.iter().chain(q.iter()).map(|x| x.to_bits()).collect::<Vec<_>>())
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_ne!(bits(&a), bits(&c));
}

/// Batches give the same per-robot results whatever the thread count and layout.
#[test]
fn batch_results_do_not_depend_on_threads() {
    let d = defaults(&[], &[]);
    let nominal = PhysicalParams::nominal(&d.robot);
    let run = |threads: usize| {
        let mut b =
            BatchSim::new(&d.sim, &d.robot, d.model.clone(), &flat(), 4, Layout::Separate, threads, |_| nominal)
                .unwrap();
        let stats = lure::sim::scripted::run(&mut b, 1.5, true, None);
        stats.iter().map(|s| (s.final_xy_m, s.final_base_height_m)).collect::<Vec<_>>()
    };
    assert_eq!(run(1), run(2));
}

/// Dropped from 0.5 m with the motors off, the robot never gains mechanical energy and comes to rest
/// on the ground without exploding.
#[test]
fn drop_does_not_gain_energy_or_explode() {
    for model in [JointModel::Impulse, JointModel::Multibody] {
        let name = format!("{model:?}").to_lowercase();
        let d = defaults(&["pd.kp_nm_per_rad=0", "pd.kd_nm_s_per_rad=0"], &[&format!("joint_model={name}")]);
        let mut w = world_with_robot(&d, &flat());
        let high = Pose::from_parts(Vec3::new(0.0, 0.0, 0.8), Quat::from_rotation_x(0.2));
        w.reset_robot(0, high);
        let e0 = w.mechanical_energy_j(0);
        let mut max_e = f32::MIN;
        run(&mut w, 3.0, |w| max_e = max_e.max(w.mechanical_energy_j(0)));
        let s = w.state(0);
        eprintln!("{name}: energy {e0:.2} J at release, max {max_e:.2} J, final {:.2} J", w.mechanical_energy_j(0));
        // 1% of the initial energy as numerical tolerance (about 1 J).
        assert!(max_e <= e0 * 1.01, "{name}: energy grew from {e0} to {max_e} J");
        assert!(s.world_from_base.translation.is_finite() && s.joint_vel_radps.iter().all(|v| v.is_finite()));
        assert!(s.base_linvel_world.length() < 0.5, "{name}: still moving at {:?}", s.base_linvel_world);
        assert!(s.world_from_base.translation.z > 0.0 && s.world_from_base.translation.z < 0.3);
    }
}

/// A rear thigh driven to 4.4 rad (3.5 rad from standing, past the +-pi wrap) reads 4.4 and stays there
/// instead of spinning.
#[test]
fn joints_read_across_their_whole_range() {
    let d = defaults(&[], &[]);
    let mut w = world_with_robot(&d, &flat());
    w.reset_robot(0, Pose::from_parts(Vec3::new(0.0, 0.0, 1.0), Quat::IDENTITY));
    w.fix_base(0, true);
    let mut targets = *w.robots[0].default_joint_pos();
    let rl_thigh = 7;
    targets[rl_thigh] = 4.4;
    w.set_targets(0, &targets);
    let mut max_speed = 0.0f32;
    run(&mut w, 2.0, |w| max_speed = max_speed.max(w.state(0).joint_vel_radps[rl_thigh].abs()));
    let q = w.state(0).joint_pos_rad[rl_thigh];
    assert!((q - 4.4).abs() < 0.1, "read {q} rad");
    assert!(max_speed < 40.0, "the joint spun at {max_speed} rad/s");
}

/// A robot thrown upside down with its motors flailing (random targets at 50 Hz) tumbles without
/// exploding: links stay slow and joints together.
#[test]
fn tumbling_robot_with_flailing_motors_does_not_explode() {
    let d = defaults(&[], &[]);
    let mut w = world_with_robot(&d, &flat());
    w.reset_robot(0, Pose::from_parts(Vec3::new(0.0, 0.0, 0.6), Quat::from_rotation_x(2.8)));
    let mut rng = Rng::seed(5);
    let (mut vmax, mut sep) = (0.0f32, 0.0f32);
    for k in 0..1500 {
        if k % 4 == 0 {
            let mut q = *w.robots[0].default_joint_pos();
            for x in &mut q {
                *x += rng.uniform(-1.5, 1.5);
            }
            w.set_targets(0, &q);
        }
        w.step();
        for h in w.robots[0].body_handles() {
            vmax = vmax.max(w.physics.bodies[*h].linvel().length());
        }
        sep = sep.max(w.robots[0].max_joint_separation_m(&w.physics));
    }
    eprintln!("tumbling: max link speed {vmax:.2} m/s, max joint separation {:.1} mm", sep * 1e3);
    assert!(vmax < 15.0, "a link reached {vmax} m/s");
    assert!(sep < 0.03, "joints separated by {sep} m");
}

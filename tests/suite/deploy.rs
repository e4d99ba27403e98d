//! The deploy runtime's pieces: the state estimator against the simulator's truth, the robot seen only
//! through its sensors (mocap at 120 Hz, 5-10 ms late, 1 mm noise, a 0.5 s dropout).

use super::util::repo;
use lure::config::{self, DeployConfig, Overrides};
use lure::deploy::{TrialSpec, estimator_trial};
use lure::locomotion::policy::{TrackerChoice, tracker_factory};
use lure::sim::Setup;

#[test]
fn the_estimator_tracks_the_true_state_through_a_mocap_dropout() {
    let sets = Overrides::default();
    let setup =
        Setup::load(Some(&repo().join("configs/robot.toml")), Some(&repo().join("configs/sim.toml")), "flat", &sets)
            .unwrap();
    let cfg = config::load::<DeployConfig>(Some(&repo().join("configs/deploy.toml")), &[]).unwrap().value;
    let shipped = TrackerChoice::File(repo().join("assets/policies/tracker.safetensors"));
    let mut tracker = tracker_factory(&shipped, &[], &setup.sim_cfg, &setup.model)().unwrap();
    let spec =
        TrialSpec { seconds: 6.0, forward_mps: 1.0, yaw_rate_radps: 0.0, dropout_at_s: 3.0, dropout_s: 0.5, seed: 1 };
    let r = estimator_trial(&setup, &cfg, tracker.as_mut(), &spec).unwrap();
    assert!(r.mocap_frames > 500, "{r:?}");
    assert!(r.velocity_rms_error_mps < 0.05, "{r:?}");
    assert!(r.max_drift_in_dropout_m < 0.1, "{r:?}");
    assert!(r.position_rms_error_m < 0.01, "{r:?}");
    // Without the mocap's correction the estimate drifts: the filter is what holds it.
    let blind = TrialSpec { dropout_at_s: 1.0, dropout_s: 2.9, ..spec };
    let b = estimator_trial(&setup, &cfg, tracker.as_mut(), &blind).unwrap();
    assert!(b.max_drift_in_dropout_m > r.max_drift_in_dropout_m, "{b:?}");
}

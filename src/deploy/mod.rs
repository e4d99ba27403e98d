//! The runtime next to the robot (DESIGN `deploy/`): the state estimator, the simulated robot seen only
//! through its sensors, and the estimator's trial against the simulator's truth. (The `lure deploy` loop,
//! the robots behind one trait and the watchdog build on these.)

pub mod estimator;
pub mod sim_sensors;
pub mod trial;

pub use estimator::{Estimate, Estimator, LegKinematics, Proprioception};
pub use sim_sensors::{MocapSample, SimSensors};
pub use trial::{TrialReport, TrialSpec, estimator_trial};

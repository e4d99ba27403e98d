//! The runtime next to the robot (DESIGN `deploy/`): the loop (`runtime`), the state estimator, the robots
//! behind one trait (the real-time simulator seen only through its sensors, the Unitree Go2 over DDS, a
//! dry run), safety (the start sequence, the watchdog, limits), and the estimator's trial against the
//! simulator's truth.

pub mod bench;
pub mod cdr;
pub mod estimator;
pub mod go2;
pub mod go2_dds;
pub mod robot;
pub mod runtime;
pub mod safety;
pub mod sim_sensors;
pub mod telemetry;
pub mod trial;

pub use estimator::{Estimate, Estimator, LegKinematics, Proprioception};
pub use sim_sensors::{MocapSample, SimSensors};
pub use trial::{TrialReport, TrialSpec, estimator_trial};

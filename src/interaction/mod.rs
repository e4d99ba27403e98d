//! What the person says and shows, turned into the navigation module's inputs.

pub mod gesture;

pub use gesture::{GESTURE_DIM, gesture_command};
pub mod bert;
pub mod encoder;
pub mod grounding;
pub mod paraphrase;
pub mod phonetic;
pub mod speech;
pub mod text;
pub mod verbal;

//! What `lure train nav` and `lure eval nav` share: the arguments naming their inputs.

use super::SetupArgs;
use crate::interaction::text::EncoderSpec;
use crate::locomotion::policy::TrackerChoice;
use crate::nav::context::{NavContext, NavInputs};
use std::path::PathBuf;

/// What `lure train nav` and `lure eval nav` read: the sessions, the configs, the tracker and the encoder.
#[derive(Debug, clap::Args)]
pub struct NavInputArgs {
    #[command(flatten)]
    pub setup: SetupArgs,
    /// Sessions (searched recursively for .mcap), e.g. the default data set data/sessions.
    #[arg(long, value_name = "DIR")]
    pub data: PathBuf,
    /// Subjects whose sessions to use (repeatable) [default: 1, the main demonstrator].
    #[arg(long = "subject", default_values_t = vec!["1".to_string()])]
    pub subjects: Vec<String>,
    /// Navigation config [default: configs/nav.toml, else the embedded copy]; override keys with
    /// `--set nav.KEY=VALUE`.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// The robots' velocity tracker: a learned one's file, `trot` (the trot controller) or `shipped` (the
    /// shipped learned tracker); its run-time options with `--set tracker.KEY=VALUE`.
    #[arg(long, value_name = "FILE|trot|shipped", default_value = "shipped")]
    pub tracker: TrackerChoice,
    /// The text encoder: `minilm` (embedded, offline), `e5:DIR` (the paper's E5, a local Hugging Face
    /// directory with config.json, tokenizer.json, model.safetensors; "query: " prefix) or `bert:DIR` (a
    /// BERT sentence-transformer, no prefix).
    #[arg(long, value_name = "SPEC", default_value = "minilm")]
    pub encoder: EncoderSpec,
}

/// The configs a navigation command reads.
const READS: &[&str] = &["robot", "sim", "scene", "nav", "tracker"];

impl NavInputArgs {
    /// Loads the set-up, the sessions, the configs, the tracker and the encoder.
    pub fn load(&self) -> anyhow::Result<NavContext> {
        let sets = self.setup.overrides(READS)?;
        let setup = self.setup.load(&sets)?;
        let inputs = NavInputs {
            data: &self.data,
            subjects: &self.subjects,
            config: self.config.as_deref(),
            sets: &sets,
            tracker: &self.tracker,
            encoder: &self.encoder,
        };
        NavContext::load(setup, &inputs)
    }
}

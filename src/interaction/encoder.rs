//! The text-encoder interface every encoder implements (the embedded MiniLM in `text`, local BERT models
//! in `bert`).

/// Why a text could not be embedded.
#[derive(Debug, thiserror::Error)]
pub enum TextError {
    #[error("text encoder {encoder}: {message}")]
    Encoder { encoder: String, message: String },
}

/// Sentence embeddings of verbal commands.
pub trait TextEncoder: Send {
    /// The embedding space's identity (model, revision, pooling): equal identities, comparable vectors.
    fn identity(&self) -> String;
    fn dim(&self) -> usize;
    /// Unit-length embeddings, one per text, in order.
    fn embed_batch(&self, texts: &[&str]) -> Result<Vec<Vec<f32>>, TextError>;
}

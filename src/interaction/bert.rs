//! A BERT sentence encoder loaded with candle from a local model directory, the way Hugging Face saves one
//! (`config.json`, `tokenizer.json`, `model.safetensors`): E5 (the paper's encoder, `intfloat/e5-*-v2`,
//! with its "query: " prefix) or any BERT sentence-transformer (no prefix). Attention-masked mean pooling
//! over the last hidden states, then unit length, as both define their embeddings.

use super::encoder::{TextEncoder, TextError};
use candle_core::{DType, Device, Tensor};
use candle_nn::VarBuilder;
use candle_transformers::models::bert::{BertModel, Config};
use std::path::{Path, PathBuf};
use tokenizers::{PaddingParams, PaddingStrategy, Tokenizer, TruncationParams};

/// Which family a local model belongs to: its text prefix and its name in the identity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BertFamily {
    /// E5: texts are queries, "query: " + text.
    E5,
    /// A sentence-transformer: the text as it is.
    SentenceTransformer,
}

impl BertFamily {
    pub fn prefix(self) -> &'static str {
        match self {
            Self::E5 => "query: ",
            Self::SentenceTransformer => "",
        }
    }
    fn name(self) -> &'static str {
        match self {
            Self::E5 => "e5",
            Self::SentenceTransformer => "bert",
        }
    }
}

/// A BERT encoder from a local directory; CPU.
pub struct BertEncoder {
    model: BertModel,
    tokenizer: Tokenizer,
    family: BertFamily,
    dim: usize,
    identity: String,
    dir: PathBuf,
}

fn fail(path: &Path, message: impl std::fmt::Display) -> TextError {
    // candle appends a backtrace to some messages: the first line says it.
    let message = message.to_string();
    let first = message.lines().next().unwrap_or_default().trim().to_string();
    TextError::Encoder { encoder: path.display().to_string(), message: first }
}

/// FNV-1a over 64-bit words (the tail byte-wise): a fingerprint of the files that define the embedding
/// space, fast enough for a model of a gigabyte.
fn fingerprint(mut h: u64, bytes: &[u8]) -> u64 {
    let mut words = bytes.chunks_exact(8);
    for w in &mut words {
        h ^= u64::from_le_bytes(w.try_into().unwrap_or_default());
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    for b in words.remainder() {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

impl BertEncoder {
    /// Loads `dir/config.json`, `dir/tokenizer.json` and `dir/model.safetensors`; errors name the file.
    pub fn load(dir: &Path, family: BertFamily) -> Result<Self, TextError> {
        if !dir.is_dir() {
            return Err(fail(dir, "no such model directory (expected config.json, tokenizer.json, model.safetensors)"));
        }
        let config_path = dir.join("config.json");
        let config_text = std::fs::read_to_string(&config_path).map_err(|e| fail(&config_path, e))?;
        let raw: serde_json::Value = serde_json::from_str(&config_text).map_err(|e| fail(&config_path, e))?;
        let config: Config = serde_json::from_value(raw.clone()).map_err(|e| fail(&config_path, e))?;
        if let Some(t) = raw.get("model_type").and_then(|t| t.as_str())
            && t != "bert"
        {
            return Err(fail(&config_path, format!("model_type {t:?}: only BERT models are supported")));
        }
        let dim = raw.get("hidden_size").and_then(|v| v.as_u64()).ok_or_else(|| fail(&config_path, "no hidden_size"))?
            as usize;
        let max_len = raw.get("max_position_embeddings").and_then(|v| v.as_u64()).unwrap_or(512) as usize;

        let tok_path = dir.join("tokenizer.json");
        let tok_bytes = std::fs::read(&tok_path).map_err(|e| fail(&tok_path, e))?;
        let mut tokenizer = Tokenizer::from_bytes(&tok_bytes).map_err(|e| fail(&tok_path, e))?;
        tokenizer.with_padding(Some(PaddingParams { strategy: PaddingStrategy::BatchLongest, ..Default::default() }));
        tokenizer
            .with_truncation(Some(TruncationParams { max_length: max_len.min(512), ..Default::default() }))
            .map_err(|e| fail(&tok_path, e))?;
        if let Some(v) = raw.get("vocab_size").and_then(|v| v.as_u64())
            && tokenizer.get_vocab_size(true) as u64 > v
        {
            return Err(fail(
                &tok_path,
                format!("{} tokens, more than the model's vocab_size {v}", tokenizer.get_vocab_size(true)),
            ));
        }

        let weights_path = dir.join("model.safetensors");
        let weights = std::fs::read(&weights_path).map_err(|e| fail(&weights_path, e))?;
        let tensors = candle_core::safetensors::load_buffer(&weights, &Device::Cpu)
            .map_err(|e| fail(&weights_path, format!("not a safetensors file: {e}")))?;
        let vb = VarBuilder::from_tensors(tensors, DType::F32, &Device::Cpu);
        let model = BertModel::load(vb, &config).map_err(|e| fail(&weights_path, e))?;

        let name = raw
            .get("_name_or_path")
            .and_then(|v| v.as_str())
            .filter(|s| !s.is_empty())
            .map(str::to_string)
            .unwrap_or_else(|| dir.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default());
        let mut h = fingerprint(0xcbf2_9ce4_8422_2325, config_text.as_bytes());
        h = fingerprint(h, &tok_bytes);
        h = fingerprint(h, &weights);
        let identity = format!("{} {name} #{h:016x} (mean pooling, prefix {:?})", family.name(), family.prefix());
        Ok(Self { model, tokenizer, family, dim, identity, dir: dir.to_path_buf() })
    }

    fn forward(&self, texts: &[&str]) -> Result<Vec<Vec<f32>>, TextError> {
        let inputs: Vec<String> = texts.iter().map(|t| format!("{}{t}", self.family.prefix())).collect();
        let enc = self.tokenizer.encode_batch(inputs, true).map_err(|e| fail(&self.dir, e))?;
        let n = enc.len();
        let len = enc.first().map_or(0, |e| e.get_ids().len());
        let flat = |f: &dyn Fn(&tokenizers::Encoding) -> &[u32]| -> Vec<u32> {
            enc.iter().flat_map(|e| f(e).iter().copied()).collect()
        };
        let ids = flat(&|e| e.get_ids());
        let types = flat(&|e| e.get_type_ids());
        let mask = flat(&|e| e.get_attention_mask());
        let run = || -> candle_core::Result<Vec<Vec<f32>>> {
            let ids = Tensor::from_vec(ids, (n, len), &Device::Cpu)?;
            let types = Tensor::from_vec(types, (n, len), &Device::Cpu)?;
            let mask = Tensor::from_vec(mask, (n, len), &Device::Cpu)?;
            let hidden = self.model.forward(&ids, &types, Some(&mask))?;
            let m = mask.to_dtype(DType::F32)?.unsqueeze(2)?;
            let summed = hidden.broadcast_mul(&m)?.sum(1)?;
            let count = m.sum(1)?.clamp(1e-9, f64::MAX)?;
            summed.broadcast_div(&count)?.to_vec2::<f32>()
        };
        let pooled = run().map_err(|e| fail(&self.dir, e))?;
        pooled
            .into_iter()
            .zip(texts)
            .map(|(v, t)| {
                let norm = v.iter().map(|x| x * x).sum::<f32>().sqrt();
                if norm.is_finite() && norm > 0.0 {
                    Ok(v.into_iter().map(|x| x / norm).collect())
                } else {
                    Err(fail(&self.dir, format!("a non-finite or zero embedding for {t:?}")))
                }
            })
            .collect()
    }
}

impl TextEncoder for BertEncoder {
    fn identity(&self) -> String {
        self.identity.clone()
    }
    fn dim(&self) -> usize {
        self.dim
    }
    fn embed_batch(&self, texts: &[&str]) -> Result<Vec<Vec<f32>>, TextError> {
        // Batches of 32, so that one long text does not pad every other.
        let mut out = Vec::with_capacity(texts.len());
        for chunk in texts.chunks(32) {
            out.extend(self.forward(chunk)?);
        }
        Ok(out)
    }
}

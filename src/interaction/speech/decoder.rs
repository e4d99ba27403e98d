//! Whisper's text decoder with a key-value cache: the prompt and the start tokens go through once, then one
//! token per step (candle-transformers' decoder recomputes the whole sequence every step, which a prompt
//! makes several times slower). Pre-norm blocks: causal self-attention, cross-attention over the audio
//! features (their keys and values computed once per segment), a GELU MLP; the output projection is the
//! token embedding, transposed.

use candle_core::{D, Result, Tensor};
use candle_nn::{Embedding, LayerNorm, Linear, Module, VarBuilder};

struct Attention {
    q: Linear,
    k: Linear,
    v: Linear,
    out: Linear,
    heads: usize,
}

fn linear(vb: &VarBuilder, d_in: usize, d_out: usize, bias: bool) -> Result<Linear> {
    let w = vb.get((d_out, d_in), "weight")?;
    let b = if bias { Some(vb.get(d_out, "bias")?) } else { None };
    Ok(Linear::new(w, b))
}

fn norm(vb: &VarBuilder, d: usize) -> Result<LayerNorm> {
    Ok(LayerNorm::new(vb.get(d, "weight")?, vb.get(d, "bias")?, 1e-5))
}

impl Attention {
    fn load(vb: VarBuilder, d: usize, heads: usize) -> Result<Self> {
        Ok(Self {
            q: linear(&vb.pp("q_proj"), d, d, true)?,
            k: linear(&vb.pp("k_proj"), d, d, false)?,
            v: linear(&vb.pp("v_proj"), d, d, true)?,
            out: linear(&vb.pp("out_proj"), d, d, true)?,
            heads,
        })
    }

    /// (1, T, d) -> (1, heads, T, d / heads).
    fn split(&self, x: &Tensor) -> Result<Tensor> {
        let (b, t, d) = x.dims3()?;
        x.reshape((b, t, self.heads, d / self.heads))?.transpose(1, 2)?.contiguous()
    }

    /// Scaled dot-product attention of `q` over `k`, `v` (split), with an additive mask.
    fn attend(&self, q: &Tensor, k: &Tensor, v: &Tensor, mask: Option<&Tensor>) -> Result<Tensor> {
        let dh = q.dim(D::Minus1)?;
        let mut w = (q.matmul(&k.t()?)? / (dh as f64).sqrt())?;
        if let Some(m) = mask {
            w = w.broadcast_add(m)?;
        }
        let w = candle_nn::ops::softmax_last_dim(&w)?;
        let (b, h, t, dh) = q.dims4()?;
        let y = w.matmul(v)?.transpose(1, 2)?.reshape((b, t, h * dh))?;
        self.out.forward(&y)
    }
}

struct Block {
    self_attn: Attention,
    self_ln: LayerNorm,
    cross_attn: Attention,
    cross_ln: LayerNorm,
    fc1: Linear,
    fc2: Linear,
    mlp_ln: LayerNorm,
    /// The self-attention's keys and values so far, split; the cross-attention's for this segment.
    cache: Option<(Tensor, Tensor)>,
    cross: Option<(Tensor, Tensor)>,
}

/// The decoder, its caches per segment.
pub struct Decoder {
    embed: Embedding,
    positions: Tensor,
    blocks: Vec<Block>,
    ln: LayerNorm,
    /// Tokens gone through so far.
    len: usize,
}

impl Decoder {
    /// From the Hugging Face names under `model.decoder` (what `whisper.rs` maps CTranslate2's onto).
    pub fn load(vb: VarBuilder, vocab: usize, d: usize, ctx: usize, heads: usize, layers: usize) -> Result<Self> {
        let blocks = (0..layers)
            .map(|i| {
                let vb = vb.pp(format!("layers.{i}"));
                Ok(Block {
                    self_attn: Attention::load(vb.pp("self_attn"), d, heads)?,
                    self_ln: norm(&vb.pp("self_attn_layer_norm"), d)?,
                    cross_attn: Attention::load(vb.pp("encoder_attn"), d, heads)?,
                    cross_ln: norm(&vb.pp("encoder_attn_layer_norm"), d)?,
                    fc1: linear(&vb.pp("fc1"), d, 4 * d, true)?,
                    fc2: linear(&vb.pp("fc2"), 4 * d, d, true)?,
                    mlp_ln: norm(&vb.pp("final_layer_norm"), d)?,
                    cache: None,
                    cross: None,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            embed: Embedding::new(vb.get((vocab, d), "embed_tokens.weight")?, d),
            positions: vb.get((ctx, d), "embed_positions.weight")?,
            blocks,
            ln: norm(&vb.pp("layer_norm"), d)?,
            len: 0,
        })
    }

    /// A new segment: its audio features (1, frames, d); the caches emptied.
    pub fn start(&mut self, features: &Tensor) -> Result<()> {
        self.len = 0;
        for b in &mut self.blocks {
            b.cache = None;
            let k = b.cross_attn.split(&b.cross_attn.k.forward(features)?)?;
            let v = b.cross_attn.split(&b.cross_attn.v.forward(features)?)?;
            b.cross = Some((k, v));
        }
        Ok(())
    }

    /// The next tokens (1, n) after those already given; the final hidden state at each (n, d).
    pub fn step(&mut self, tokens: &Tensor) -> Result<Tensor> {
        let n = tokens.dim(1)?;
        let mut x = self.embed.forward(tokens)?.broadcast_add(&self.positions.narrow(0, self.len, n)?)?;
        // Causal within the new tokens; every cached one is visible.
        let mask = if n > 1 {
            let past = self.len;
            let m: Vec<f32> = (0..n)
                .flat_map(|i| (0..past + n).map(move |j| if j > past + i { f32::NEG_INFINITY } else { 0.0 }))
                .collect();
            Some(Tensor::from_vec(m, (n, past + n), tokens.device())?)
        } else {
            None
        };
        for b in &mut self.blocks {
            let h = b.self_ln.forward(&x)?;
            let q = b.self_attn.split(&b.self_attn.q.forward(&h)?)?;
            let k = b.self_attn.split(&b.self_attn.k.forward(&h)?)?;
            let v = b.self_attn.split(&b.self_attn.v.forward(&h)?)?;
            let (k, v) = match b.cache.take() {
                Some((k0, v0)) => (Tensor::cat(&[&k0, &k], 2)?, Tensor::cat(&[&v0, &v], 2)?),
                None => (k, v),
            };
            x = (x + b.self_attn.attend(&q, &k, &v, mask.as_ref())?)?;
            b.cache = Some((k, v));
            let h = b.cross_ln.forward(&x)?;
            let q = b.cross_attn.split(&b.cross_attn.q.forward(&h)?)?;
            let (ck, cv) = b.cross.as_ref().ok_or_else(|| candle_core::Error::Msg("decoder not started".into()))?;
            x = (&x + b.cross_attn.attend(&q, ck, cv, None)?)?;
            let h = b.mlp_ln.forward(&x)?;
            x = (&x + b.fc2.forward(&b.fc1.forward(&h)?.gelu_erf()?)?)?;
        }
        self.len += n;
        self.ln.forward(&x)?.squeeze(0)
    }

    /// The logits of hidden states (k, d): (k, vocab).
    pub fn logits(&self, hidden: &Tensor) -> Result<Tensor> {
        hidden.matmul(&self.embed.embeddings().t()?)
    }
}

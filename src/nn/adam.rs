//! Adam with bias correction; its moments are plain tensors keyed by variable name, so they can be
//! saved beside the weights and a run resumed exactly.

use candle_core::{Device, Result, Tensor, Var};
use std::collections::HashMap;
use std::path::Path;

/// Adam with bias correction; its moments are plain tensors keyed by variable name.
pub struct Adam {
    pub lr: f64,
    pub step: u64,
    pub m: HashMap<String, Tensor>,
    pub v: HashMap<String, Tensor>,
}

impl Adam {
    pub fn new(lr: f64) -> Self {
        Self { lr, step: 0, m: HashMap::new(), v: HashMap::new() }
    }

    /// One step on `vars` with `grads` scaled by `scale` (gradient clipping).
    pub fn apply(&mut self, vars: &[(String, Var)], grads: &[Option<Tensor>], scale: f64) -> Result<()> {
        let (b1, b2, eps) = (0.9f64, 0.999f64, 1e-8f64);
        self.step += 1;
        let c1 = 1.0 - b1.powi(self.step as i32);
        let c2 = 1.0 - b2.powi(self.step as i32);
        for ((name, var), g) in vars.iter().zip(grads) {
            let Some(g) = g else { continue };
            let g = (g * scale)?;
            let m = match self.m.get(name) {
                Some(m) => ((m * b1)? + (&g * (1.0 - b1))?)?,
                None => (&g * (1.0 - b1))?,
            };
            let v = match self.v.get(name) {
                Some(v) => ((v * b2)? + (g.sqr()? * (1.0 - b2))?)?,
                None => (g.sqr()? * (1.0 - b2))?,
            };
            let update = ((&m / c1)? / ((&v / c2)?.sqrt()? + eps)?)?;
            var.set(&(var.as_tensor() - (update * self.lr)?)?)?;
            self.m.insert(name.clone(), m);
            self.v.insert(name.clone(), v);
        }
        Ok(())
    }

    /// Writes the moments (`m.NAME`, `v.NAME`) as safetensors; the step count goes in the caller's record.
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut moments: HashMap<String, Tensor> = HashMap::new();
        for (k, t) in &self.m {
            moments.insert(format!("m.{k}"), t.clone());
        }
        for (k, t) in &self.v {
            moments.insert(format!("v.{k}"), t.clone());
        }
        candle_core::safetensors::save(&moments, path)
    }

    /// Adam at `step` with the moments [`Adam::save`] wrote.
    pub fn load(path: &Path, lr: f64, step: u64) -> Result<Self> {
        let mut adam = Self::new(lr);
        adam.step = step;
        for (k, t) in candle_core::safetensors::load(path, &Device::Cpu)? {
            if let Some(name) = k.strip_prefix("m.") {
                adam.m.insert(name.to_string(), t);
            } else if let Some(name) = k.strip_prefix("v.") {
                adam.v.insert(name.to_string(), t);
            }
        }
        Ok(adam)
    }
}

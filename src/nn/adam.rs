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
    ///
    /// One pass per variable over plain slices; the arithmetic, in f32, is the one the tensor expression
    /// `m / c1 / (sqrt(v / c2) + eps)` (with candle's scalar ops, `x * a + b`) would do, to the bit.
    pub fn apply(&mut self, vars: &[(String, Var)], grads: &[Option<Tensor>], scale: f64) -> Result<()> {
        let (b1, b2, eps) = (0.9f64, 0.999f64, 1e-8f64);
        self.step += 1;
        let c1 = 1.0 - b1.powi(self.step as i32);
        let c2 = 1.0 - b2.powi(self.step as i32);
        let f = |x: f64| x as f32;
        let (scale_f, b1f, b2f, one_b1, one_b2) = (f(scale), f(b1), f(b2), f(1.0 - b1), f(1.0 - b2));
        let (inv_c1, inv_c2, eps_f, lr_f) = (f(1.0 / c1), f(1.0 / c2), f(eps), f(self.lr));
        let flat = |t: &Tensor| t.flatten_all()?.to_vec1::<f32>();
        for ((name, var), g) in vars.iter().zip(grads) {
            let Some(g) = g else { continue };
            let g = flat(g)?;
            let mut w = flat(var.as_tensor())?;
            let m_old = self.m.get(name).map(flat).transpose()?;
            let v_old = self.v.get(name).map(flat).transpose()?;
            let n = w.len();
            if g.len() != n
                || m_old.as_ref().is_some_and(|m| m.len() != n)
                || v_old.as_ref().is_some_and(|v| v.len() != n)
            {
                candle_core::bail!("adam: {name}: gradient or moments of another size than the variable ({n})");
            }
            let (mut m, mut v) = (vec![0.0f32; n], vec![0.0f32; n]);
            for k in 0..n {
                let gk = g[k] * scale_f + 0.0;
                let gm = gk * one_b1 + 0.0;
                let gv = (gk * gk) * one_b2 + 0.0;
                m[k] = m_old.as_ref().map_or(gm, |o| (o[k] * b1f + 0.0) + gm);
                v[k] = v_old.as_ref().map_or(gv, |o| (o[k] * b2f + 0.0) + gv);
                let update = (m[k] * inv_c1 + 0.0) / ((v[k] * inv_c2 + 0.0).sqrt() + eps_f);
                w[k] -= update * lr_f + 0.0;
            }
            let shape = var.as_tensor().shape().clone();
            let dev = var.as_tensor().device().clone();
            var.set(&Tensor::from_vec(w, shape.clone(), &dev)?)?;
            self.m.insert(name.clone(), Tensor::from_vec(m, shape.clone(), &dev)?);
            self.v.insert(name.clone(), Tensor::from_vec(v, shape, &dev)?);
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Adam as tensor expressions (candle's scalar ops are `x * a + b` in f32).
    fn reference_step(
        w: &Tensor,
        m: &Option<Tensor>,
        v: &Option<Tensor>,
        g: &Tensor,
        step: i32,
    ) -> (Tensor, Tensor, Tensor) {
        let (b1, b2, eps, lr, scale) = (0.9f64, 0.999f64, 1e-8f64, 3e-3f64, 0.5f64);
        let g = (g * scale).unwrap();
        let m = match m {
            Some(m) => ((m * b1).unwrap() + (&g * (1.0 - b1)).unwrap()).unwrap(),
            None => (&g * (1.0 - b1)).unwrap(),
        };
        let v = match v {
            Some(v) => ((v * b2).unwrap() + (g.sqr().unwrap() * (1.0 - b2)).unwrap()).unwrap(),
            None => (g.sqr().unwrap() * (1.0 - b2)).unwrap(),
        };
        let (c1, c2) = (1.0 - b1.powi(step), 1.0 - b2.powi(step));
        let update = ((&m / c1).unwrap() / ((&v / c2).unwrap().sqrt().unwrap() + eps).unwrap()).unwrap();
        ((w - (update * lr).unwrap()).unwrap(), m, v)
    }

    #[test]
    fn a_step_is_the_tensor_expression_to_the_bit() {
        let dev = Device::Cpu;
        let w0 = Tensor::new(&[[0.3f32, -1.2, 2.5], [1e-3, 0.0, -7.0]], &dev).unwrap();
        let var = Var::from_tensor(&w0).unwrap();
        let vars = vec![("w".to_string(), var.clone())];
        let mut adam = Adam::new(3e-3);
        let (mut w, mut m, mut v) = (w0, None, None);
        for step in 1..=4 {
            let k = step as f32;
            let g = Tensor::new(&[[0.1f32 * k, -2.0, 1e-6], [-0.0, 3.0 / k, 0.7]], &dev).unwrap();
            adam.apply(&vars, &[Some(g.clone())], 0.5).unwrap();
            let (w2, m2, v2) = reference_step(&w, &m, &v, &g, step);
            let bits = |t: &Tensor| {
                t.flatten_all().unwrap().to_vec1::<f32>().unwrap().iter().map(|x| x.to_bits()).collect::<Vec<_>>()
            };
            assert_eq!(bits(var.as_tensor()), bits(&w2), "weights, step {step}");
            assert_eq!(bits(&adam.m["w"]), bits(&m2), "first moment, step {step}");
            assert_eq!(bits(&adam.v["w"]), bits(&v2), "second moment, step {step}");
            (w, m, v) = (w2, Some(m2), Some(v2));
        }
    }
}

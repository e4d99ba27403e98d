//! Training data of the navigation policy: rows of policy inputs with the local expert's goal, from the
//! demonstrations (BC) and from rollouts (DAgger), aggregated; and fitting the policy to them (eq. 1).

use super::policy::NavPolicy;
use crate::nn::Adam;
use crate::rng::Rng;
use candle_core::{Device, Tensor};

/// Rows of inputs and 2-d goal labels.
#[derive(Debug, Clone, Default)]
pub struct Dataset {
    pub dim: usize,
    pub rows: Vec<f32>,
    pub labels: Vec<[f32; 2]>,
}

impl Dataset {
    pub fn new(dim: usize) -> Self {
        Self { dim, rows: Vec::new(), labels: Vec::new() }
    }

    pub fn len(&self) -> usize {
        self.labels.len()
    }

    pub fn is_empty(&self) -> bool {
        self.labels.is_empty()
    }

    pub fn push(&mut self, row: &[f32], label: [f32; 2]) {
        debug_assert_eq!(row.len(), self.dim);
        self.rows.extend_from_slice(row);
        self.labels.push(label);
    }

    pub fn extend(&mut self, other: Dataset) {
        self.rows.extend(other.rows);
        self.labels.extend(other.labels);
    }

    /// Keeps a random subset of at most `max` rows.
    pub fn cap(&mut self, max: usize, rng: &mut Rng) {
        let n = self.len();
        if n <= max {
            return;
        }
        let mut idx: Vec<usize> = (0..n).collect();
        for k in 0..max {
            let j = k + (rng.next_u64() % (n - k) as u64) as usize;
            idx.swap(k, j);
        }
        idx.truncate(max);
        idx.sort_unstable();
        let d = self.dim;
        let rows: Vec<f32> = idx.iter().flat_map(|i| self.rows[i * d..(i + 1) * d].iter().copied()).collect();
        let labels = idx.iter().map(|i| self.labels[*i]).collect();
        self.rows = rows;
        self.labels = labels;
    }

    /// Splits off every `k`-th row (a validation set).
    pub fn split_every(&self, k: usize) -> (Dataset, Dataset) {
        let (mut a, mut b) = (Dataset::new(self.dim), Dataset::new(self.dim));
        for i in 0..self.len() {
            let row = &self.rows[i * self.dim..(i + 1) * self.dim];
            if k > 0 && i % k == k - 1 { b.push(row, self.labels[i]) } else { a.push(row, self.labels[i]) }
        }
        (a, b)
    }
}

/// Mean squared goal error of the policy on `data` (eq. 1), m^2.
pub fn loss(p: &NavPolicy, data: &Dataset) -> anyhow::Result<f32> {
    if data.is_empty() {
        return Ok(0.0);
    }
    let mut sum = 0.0f64;
    for start in (0..data.len()).step_by(4096) {
        let n = (data.len() - start).min(4096);
        let pred = p.predict(&data.rows[start * data.dim..(start + n) * data.dim], n)?;
        for (g, l) in pred.iter().zip(&data.labels[start..start + n]) {
            sum += f64::from((g[0] - l[0]).powi(2) + (g[1] - l[1]).powi(2));
        }
    }
    Ok((sum / data.len() as f64) as f32)
}

/// `epochs` passes of minibatch Adam on the MSE; returns the mean training loss of the last epoch.
pub fn fit(
    p: &NavPolicy,
    adam: &mut Adam,
    data: &Dataset,
    epochs: usize,
    batch: usize,
    rng: &mut Rng,
) -> anyhow::Result<f32> {
    let vs = crate::nn::sorted_vars(&p.varmap)?;
    let dev = Device::Cpu;
    let mut last = 0.0;
    for _ in 0..epochs {
        let mut idx: Vec<usize> = (0..data.len()).collect();
        for k in (1..idx.len()).rev() {
            let j = (rng.next_u64() % (k as u64 + 1)) as usize;
            idx.swap(k, j);
        }
        let (mut sum, mut count) = (0.0f32, 0);
        for chunk in idx.chunks(batch.max(1)) {
            let mut x = Vec::with_capacity(chunk.len() * data.dim);
            let mut y = Vec::with_capacity(chunk.len() * 2);
            for i in chunk {
                x.extend_from_slice(&data.rows[i * data.dim..(i + 1) * data.dim]);
                y.extend_from_slice(&data.labels[*i]);
            }
            let xt = Tensor::from_slice(&x, (chunk.len(), data.dim), &dev)?;
            let yt = Tensor::from_slice(&y, (chunk.len(), 2), &dev)?;
            let l = (p.mlp.forward(&xt)? - yt)?.sqr()?.sum_keepdim(1)?.mean_all()?;
            let grads = l.backward()?;
            let gs: Vec<Option<Tensor>> = vs.iter().map(|(_, v)| grads.get(v.as_tensor()).cloned()).collect();
            let v = l.to_scalar::<f32>()?;
            anyhow::ensure!(v.is_finite(), "nav training: the loss is not finite (NaN)");
            adam.apply(&vs, &gs, 1.0)?;
            sum += v;
            count += 1;
        }
        last = sum / count.max(1) as f32;
    }
    Ok(last)
}

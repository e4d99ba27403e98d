//! Training data of the navigation policy: rows of policy inputs with the local expert's goal, from the
//! demonstrations (BC) and from rollouts (DAgger), aggregated; and fitting the policy to them (eq. 1).

use super::policy::NavPolicy;
use crate::nn::Adam;
use crate::rng::Rng;
use anyhow::Context;
use candle_core::{DType, Device, Tensor, Var};
use std::collections::HashMap;
use std::path::Path;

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

    /// Writes the rows as safetensors, exactly and compactly: columns whose every value is a byte (the
    /// binary obstacle map) as `u8`, the others as `f32`.
    pub fn save(&self, path: &Path) -> anyhow::Result<()> {
        let (n, d) = (self.len(), self.dim);
        // One row-major pass: a column is bytes while every value in it is one (-0.0 is not: its sign).
        let mut is_b = vec![true; d];
        for row in self.rows.chunks_exact(d.max(1)) {
            for (b, v) in is_b.iter_mut().zip(row) {
                *b &= v.fract() == 0.0 && (0.0..=255.0).contains(v) && v.to_bits() != (-0.0f32).to_bits();
            }
        }
        let byte_cols: Vec<u32> = (0..d as u32).filter(|c| is_b[*c as usize]).collect();
        let (mut bytes, mut floats) = (Vec::new(), Vec::new());
        for row in self.rows.chunks_exact(d.max(1)) {
            for (v, byte) in row.iter().zip(&is_b) {
                if *byte { bytes.push(*v as u8) } else { floats.push(*v) }
            }
        }
        let dev = Device::Cpu;
        let nb = byte_cols.len();
        let labels: Vec<f32> = self.labels.iter().flatten().copied().collect();
        let t: HashMap<String, Tensor> = [
            ("byte_columns", Tensor::from_vec(byte_cols, nb, &dev)?),
            ("dim", Tensor::from_vec(vec![d as u32], 1, &dev)?),
            ("bytes", Tensor::from_vec(bytes, (n, nb), &dev)?),
            ("floats", Tensor::from_vec(floats, (n, d - nb), &dev)?),
            ("labels", Tensor::from_vec(labels, (n, 2), &dev)?),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        candle_core::safetensors::save(&t, path).with_context(|| format!("writing {}", path.display()))
    }

    /// Reads what [`Dataset::save`] wrote; `dim` must match.
    pub fn load(path: &Path, dim: usize) -> anyhow::Result<Self> {
        let ctx = || format!("data set {}", path.display());
        let t = candle_core::safetensors::load(path, &Device::Cpu).with_context(ctx)?;
        let get = |k: &str| t.get(k).with_context(|| format!("{}: no tensor `{k}`", ctx()));
        let d = get("dim")?.to_vec1::<u32>().with_context(ctx)?.first().copied().unwrap_or(0) as usize;
        anyhow::ensure!(d == dim, "{}: rows of {d} inputs, this policy takes {dim}", ctx());
        let byte_cols = get("byte_columns")?.to_vec1::<u32>().with_context(ctx)?;
        let bytes = get("bytes")?.to_dtype(DType::U8)?.to_vec2::<u8>().with_context(ctx)?;
        let floats = get("floats")?.to_vec2::<f32>().with_context(ctx)?;
        let labels = get("labels")?.to_vec2::<f32>().with_context(ctx)?;
        anyhow::ensure!(
            bytes.len() == labels.len() && floats.len() == labels.len(),
            "{}: tensors of different lengths",
            ctx()
        );
        let mut is_b = vec![false; d];
        for c in byte_cols {
            *is_b.get_mut(c as usize).with_context(|| format!("{}: byte column {c} of {d}", ctx()))? = true;
        }
        let nb = is_b.iter().filter(|b| **b).count();
        let mut out = Dataset::new(d);
        for ((b, f), l) in bytes.iter().zip(&floats).zip(&labels) {
            anyhow::ensure!(b.len() == nb && f.len() == d - nb && l.len() == 2, "{}: rows of the wrong width", ctx());
            let (mut bi, mut fi) = (b.iter(), f.iter());
            for byte in &is_b {
                let v = if *byte { bi.next().map(|x| f32::from(*x)) } else { fi.next().copied() };
                out.rows.push(v.unwrap_or_default());
            }
            out.labels.push([l[0], l[1]]);
        }
        Ok(out)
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

/// The loss of eq. (1) on a batch (`x`: rows as the network reads them, standardised; `y`: goals) and its
/// gradient for each of `vs` (the policy's variables, sorted).
///
/// The first layer's gradient is taken here, from the gradient of its output: autograd would also take the
/// gradient of the input rows, a matrix product as large as the layer's that nothing uses.
pub(crate) struct BatchGrad<'a> {
    p: &'a NavPolicy,
    vs: &'a [(String, Var)],
    /// The first layer's weight and bias, and where they are in `vs`.
    first: (&'a Tensor, &'a Tensor),
    first_at: (usize, usize),
}

impl<'a> BatchGrad<'a> {
    pub(crate) fn new(p: &'a NavPolicy, vs: &'a [(String, Var)]) -> anyhow::Result<Self> {
        let first = p.mlp.first();
        let bias = first.bias().context("nav policy: the first layer has no bias")?;
        let slot = |t: &Tensor| vs.iter().position(|(_, v)| v.as_tensor().id() == t.id());
        let (Some(w), Some(b)) = (slot(first.weight()), slot(bias)) else {
            anyhow::bail!("nav policy: the first layer's weights are not among its variables")
        };
        Ok(Self { p, vs, first: (first.weight(), bias), first_at: (w, b) })
    }

    pub(crate) fn loss_and_grads(&self, x: &Tensor, y: &Tensor) -> anyhow::Result<(Tensor, Vec<Option<Tensor>>)> {
        let (weight, bias) = self.first;
        let h0 = Var::from_tensor(&x.matmul(&weight.detach().t()?)?.broadcast_add(&bias.detach())?)?;
        let l = (self.p.mlp.forward_after_first(h0.as_tensor())? - y)?.sqr()?.sum_keepdim(1)?.mean_all()?;
        let grads = l.backward()?;
        let mut gs: Vec<Option<Tensor>> = self.vs.iter().map(|(_, v)| grads.get(v.as_tensor()).cloned()).collect();
        let g0 = grads.get(h0.as_tensor()).context("nav training: no gradient for the first layer")?;
        gs[self.first_at.0] = Some(g0.t()?.matmul(x)?);
        gs[self.first_at.1] = Some(g0.sum(0)?);
        Ok((l, gs))
    }
}

/// `epochs` passes of minibatch Adam on the MSE; returns the mean training loss of the last epoch.
pub fn fit(
    p: &NavPolicy,
    adam: &mut Adam,
    data: &Dataset,
    epochs: usize,
    batch: usize,
    lr_final_fraction: f64,
    rng: &mut Rng,
) -> anyhow::Result<f32> {
    let vs = crate::nn::sorted_vars(&p.varmap)?;
    let step = BatchGrad::new(p, &vs)?;
    let dev = Device::Cpu;
    let mut last = 0.0;
    // The learning rate falls linearly from adam.lr to lr_final_fraction of it over the fit's minibatches.
    let base_lr = adam.lr;
    let total = epochs * data.len().div_ceil(batch.max(1));
    let mut done = 0usize;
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
            let xt = p.standardize(&Tensor::from_slice(&x, (chunk.len(), data.dim), &dev)?)?;
            let yt = Tensor::from_slice(&y, (chunk.len(), 2), &dev)?;
            let (l, gs) = step.loss_and_grads(&xt, &yt)?;
            let v = l.to_scalar::<f32>()?;
            anyhow::ensure!(v.is_finite(), "nav training: the loss is not finite (NaN)");
            let along = if total > 1 { done as f64 / (total - 1) as f64 } else { 0.0 };
            adam.lr = base_lr * (1.0 - (1.0 - lr_final_fraction) * along);
            done += 1;
            let applied = adam.apply(&vs, &gs, 1.0);
            adam.lr = base_lr;
            applied?;
            sum += v;
            count += 1;
        }
        last = sum / count.max(1) as f32;
    }
    Ok(last)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_batch_gradient_is_autograds() {
        use crate::nav::policy::{NavLayout, StateInputs};
        let st = StateInputs { velocity: true, previous_goal: false, command_clock: false };
        let p = NavPolicy::new(NavLayout::new("t".into(), 5, 3, 2, st), &[8, 4], "lure", 7).unwrap();
        let d = p.meta.layout.input_dim();
        let mut rng = Rng::seed(1);
        let x: Vec<f32> = (0..6 * d).map(|_| rng.normal()).collect();
        let y: Vec<f32> = (0..12).map(|_| rng.normal()).collect();
        let (xt, yt) = (
            Tensor::from_slice(&x, (6, d), &Device::Cpu).unwrap(),
            Tensor::from_slice(&y, (6, 2), &Device::Cpu).unwrap(),
        );
        let vs = crate::nn::sorted_vars(&p.varmap).unwrap();
        let (l, gs) = BatchGrad::new(&p, &vs).unwrap().loss_and_grads(&xt, &yt).unwrap();
        // The same loss through the whole network, every gradient by autograd.
        let whole =
            (p.mlp.forward(&xt).unwrap() - &yt).unwrap().sqr().unwrap().sum_keepdim(1).unwrap().mean_all().unwrap();
        assert_eq!(l.to_scalar::<f32>().unwrap(), whole.to_scalar::<f32>().unwrap());
        let grads = whole.backward().unwrap();
        for ((name, v), g) in vs.iter().zip(&gs) {
            let want = grads.get(v.as_tensor()).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
            let got = g.as_ref().unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
            assert_eq!(got.len(), want.len(), "{name}");
            for (a, b) in got.iter().zip(&want) {
                assert!((a - b).abs() <= 1e-5 * (1.0 + b.abs()), "{name}: {a} against {b}");
            }
        }
    }

    #[test]
    fn a_saved_data_set_reads_back_exactly() {
        let mut d = Dataset::new(4);
        d.push(&[0.25, 1.0, 0.0, -3.5], [1.0, -2.0]);
        d.push(&[1e-7, 0.0, 1.0, 7.0], [0.5, 0.25]);
        d.push(&[-0.0, 1.0, 1.0, 2.0], [0.0, 0.0]);
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.safetensors");
        d.save(&p).unwrap();
        let back = Dataset::load(&p, 4).unwrap();
        assert_eq!(
            back.rows.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            d.rows.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
        assert_eq!(back.labels, d.labels);
        let e = Dataset::load(&p, 5).unwrap_err().to_string();
        assert!(e.contains("rows of 4 inputs") && e.contains("d.safetensors"), "{e}");
        Dataset::new(3).save(&p).unwrap();
        assert!(Dataset::load(&p, 3).unwrap().is_empty());
    }

    #[test]
    fn fitting_learns_with_a_falling_learning_rate_and_leaves_the_optimiser_s_rate() {
        use crate::nav::policy::{NavLayout, StateInputs};
        let inputs = StateInputs { velocity: true, previous_goal: false, command_clock: false };
        let layout = NavLayout::new("test-encoder v1".into(), 4, 3, 2, inputs);
        let mut data = Dataset::new(layout.input_dim());
        let mut rng = Rng::seed(3);
        for _ in 0..512 {
            let row: Vec<f32> = (0..layout.input_dim()).map(|_| rng.uniform(-1.0, 1.0)).collect();
            let label = [0.8 * row[0] - 0.3 * row[5], 0.5 * row[2]];
            data.push(&row, label);
        }
        let mut fitted = Vec::new();
        for fraction in [1.0, 0.05] {
            let p = NavPolicy::new(layout.clone(), &[16], "dagger", 1).unwrap();
            let before = loss(&p, &data).unwrap();
            let mut adam = Adam::new(3e-3);
            fit(&p, &mut adam, &data, 20, 64, fraction, &mut Rng::seed(9)).unwrap();
            let after = loss(&p, &data).unwrap();
            assert!(after < 0.5 * before, "fraction {fraction}: loss {before} -> {after}");
            assert_eq!(adam.lr, 3e-3, "the schedule must leave the optimiser's own rate");
            fitted.push(p.predict(&data.rows[..layout.input_dim()], 1).unwrap()[0]);
        }
        assert_ne!(fitted[0], fitted[1], "a falling rate must change the fit");
    }
}

//! The navigation policy pi_g(c, x, rho) -> g (paper III): from the gesture command m, the embedding of
//! the verbal command in force, the binary obstacle map and the robot's state, the goal (x, y) in the
//! gravity-aligned robot frame. An MLP (candle) saved as safetensors with its input layout and the text
//! encoder's identity beside it (`FILE.json`), so a policy never meets inputs it was not trained on.

pub use super::obs::{NavLayout, STATE_DIM, StateInputs};
use crate::nn::Mlp;
use anyhow::Context;
use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The shipped navigation policy, relative to a checkout.
pub const SHIPPED_NAV: &str = "assets/policies/nav.safetensors";

/// `--policy FILE|shipped` as a file (the shipped one found as [`crate::config::shipped`] finds it).
pub fn policy_file(spec: &str) -> anyhow::Result<PathBuf> {
    if spec == "shipped" {
        crate::config::shipped(SHIPPED_NAV).map_err(|e| anyhow::anyhow!("--policy shipped: {e}"))
    } else {
        Ok(PathBuf::from(spec))
    }
}

/// What is saved beside the weights.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct NavMeta {
    pub layout: NavLayout,
    pub hidden: Vec<usize>,
    /// How it was trained: lure, dagger, bc or gail.
    pub method: String,
    /// Input standardisation: each input minus `input_mean`, times `input_scale` (empty: none).
    #[serde(default)]
    pub input_mean: Vec<f32>,
    #[serde(default)]
    pub input_scale: Vec<f32>,
    /// Free-form training record (config, data, losses, wall time).
    #[serde(default)]
    pub record: serde_json::Value,
}

/// The policy network.
pub struct NavPolicy {
    pub meta: NavMeta,
    pub varmap: VarMap,
    pub mlp: Mlp,
    /// `meta.input_mean` and `meta.input_scale` as (1, d) tensors.
    norm: Option<(Tensor, Tensor)>,
}

fn side(path: &Path) -> PathBuf {
    crate::nn::sidecar(path, ".json")
}

impl NavPolicy {
    /// A new policy, its weights drawn from `seed`.
    pub fn new(layout: NavLayout, hidden: &[usize], method: &str, seed: u64) -> anyhow::Result<Self> {
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu);
        let mlp = Mlp::new(layout.input_dim(), hidden, 2, vb.pp("nav")).map_err(|e| anyhow::anyhow!("{e}"))?;
        crate::nn::seeded_init(&varmap, seed).map_err(|e| anyhow::anyhow!("{e}"))?;
        let meta = NavMeta {
            layout,
            hidden: hidden.to_vec(),
            method: method.into(),
            input_mean: Vec::new(),
            input_scale: Vec::new(),
            record: serde_json::Value::Null,
        };
        Ok(Self { meta, varmap, mlp, norm: None })
    }

    /// Standardises the inputs by the mean and standard deviation (at least `min_std`) of `rows`.
    pub fn fit_normalization(&mut self, rows: &[f32], min_std: f32) -> anyhow::Result<()> {
        let d = self.meta.layout.input_dim();
        let n = rows.len() / d.max(1);
        anyhow::ensure!(n > 0, "nav policy: no rows to standardise the inputs by");
        let (mut sum, mut sq) = (vec![0.0f64; d], vec![0.0f64; d]);
        for row in rows.chunks_exact(d) {
            for ((s, q), v) in sum.iter_mut().zip(&mut sq).zip(row) {
                *s += f64::from(*v);
                *q += f64::from(*v) * f64::from(*v);
            }
        }
        let mean: Vec<f32> = sum.iter().map(|s| (s / n as f64) as f32).collect();
        let scale = sum
            .iter()
            .zip(&sq)
            .map(|(s, q)| {
                let m = s / n as f64;
                let std = (q / n as f64 - m * m).max(0.0).sqrt() as f32;
                1.0 / std.max(min_std)
            })
            .collect();
        self.meta.input_mean = mean;
        self.meta.input_scale = scale;
        self.norm = Self::norm_tensors(&self.meta)?;
        Ok(())
    }

    fn norm_tensors(meta: &NavMeta) -> anyhow::Result<Option<(Tensor, Tensor)>> {
        let d = meta.layout.input_dim();
        if meta.input_mean.is_empty() && meta.input_scale.is_empty() {
            return Ok(None);
        }
        anyhow::ensure!(
            meta.input_mean.len() == d && meta.input_scale.len() == d,
            "input_mean / input_scale: {} / {} values for {d} inputs",
            meta.input_mean.len(),
            meta.input_scale.len()
        );
        let t = |v: &[f32]| Tensor::from_slice(v, (1, d), &Device::Cpu);
        Ok(Some((t(&meta.input_mean)?, t(&meta.input_scale)?)))
    }

    /// A batch of input rows as the network reads them: standardised, when the policy is.
    pub fn standardize(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        match &self.norm {
            Some((mean, scale)) => x.broadcast_sub(mean)?.broadcast_mul(scale),
            None => Ok(x.clone()),
        }
    }

    /// The goals for a batch of input rows (standardised first, when the policy is).
    pub fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        self.mlp.forward(&self.standardize(x)?)
    }

    /// Goals (x, y) for `n` input rows.
    pub fn predict(&self, rows: &[f32], n: usize) -> anyhow::Result<Vec<[f32; 2]>> {
        let d = self.meta.layout.input_dim();
        anyhow::ensure!(rows.len() == n * d, "nav policy: {} inputs for {n} rows of {d}", rows.len());
        let x = Tensor::from_slice(rows, (n, d), &Device::Cpu)?;
        let y = self.forward(&x)?.to_vec2::<f32>()?;
        Ok(y.into_iter().map(|r| [r[0], r[1]]).collect())
    }

    pub fn save(&self, path: &Path) -> anyhow::Result<()> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        self.varmap
            .save(path)
            .map_err(|e| anyhow::anyhow!("{e}"))
            .with_context(|| format!("writing {}", path.display()))?;
        let json = side(path);
        std::fs::write(&json, serde_json::to_string_pretty(&self.meta)?)
            .with_context(|| format!("writing {}", json.display()))?;
        Ok(())
    }

    /// The description saved beside the policy at `path` (`FILE.json`).
    pub fn read_meta(path: &Path) -> anyhow::Result<NavMeta> {
        let json = side(path);
        let text = std::fs::read_to_string(&json)
            .with_context(|| format!("nav policy {}: reading its description {}", path.display(), json.display()))?;
        serde_json::from_str(&text).with_context(|| {
            format!("nav policy {}: {} is not a nav policy description", path.display(), json.display())
        })
    }

    /// Loads a policy, refusing one whose inputs differ from `expected` (naming the field).
    pub fn load(path: &Path, expected: &NavLayout) -> anyhow::Result<Self> {
        Self::load_expecting(path, |_| expected.clone())
    }

    /// Loads a policy with its own robot-state inputs (velocity, last goal, command clock), refusing one
    /// whose encoder or map differ from `data`'s (naming the field); its layout is then `p.meta.layout`.
    pub fn load_with_own_state_inputs(path: &Path, data: &NavLayout) -> anyhow::Result<Self> {
        Self::load_expecting(path, |theirs| data.with_state_inputs_of(theirs))
    }

    /// Loads a policy, refusing one whose layout differs from what `expected` makes of the file's own.
    fn load_expecting(path: &Path, expected: impl FnOnce(&NavLayout) -> NavLayout) -> anyhow::Result<Self> {
        let json = side(path);
        let meta = Self::read_meta(path)?;
        let expected = expected(&meta.layout);
        if let Some((field, theirs, ours)) = meta.layout.mismatch(&expected) {
            anyhow::bail!(
                "nav policy {} was trained on other inputs: layout.{field} is `{theirs}` there, `{ours}` here",
                path.display()
            );
        }
        let mut p = Self::new(meta.layout.clone(), &meta.hidden, &meta.method, 0)?;
        p.varmap.load(path).map_err(|e| anyhow::anyhow!("{e}")).with_context(|| {
            format!("nav policy {}: loading weights (wrong shapes or a damaged file?)", path.display())
        })?;
        p.norm = Self::norm_tensors(&meta).with_context(|| format!("nav policy {}", json.display()))?;
        p.meta = meta;
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout() -> NavLayout {
        super::super::obs::test_layout(true, true, true)
    }

    #[test]
    fn standardised_inputs_have_zero_mean_and_unit_spread_and_survive_save_load() {
        let l = layout();
        let d = l.input_dim();
        let mut p = NavPolicy::new(l.clone(), &[16], "bc", 1).unwrap();
        // Column c takes the values c +- (c + 1) * 0.1; the last column is constant.
        let rows: Vec<f32> = (0..2)
            .flat_map(|k| {
                let sign = if k == 0 { -1.0 } else { 1.0 };
                (0..d).map(move |c| if c + 1 == d { 3.0 } else { c as f32 + sign * (c as f32 + 1.0) * 0.1 })
            })
            .collect();
        p.fit_normalization(&rows, 0.05).unwrap();
        assert!((p.meta.input_mean[2] - 2.0).abs() < 1e-5);
        assert!((p.meta.input_scale[2] - 1.0 / 0.3).abs() < 1e-3, "{}", p.meta.input_scale[2]);
        // A constant input is divided by the floor, not by zero.
        assert_eq!(p.meta.input_scale[d - 1], 1.0 / 0.05);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("nav.safetensors");
        p.save(&path).unwrap();
        let q = NavPolicy::load(&path, &l).unwrap();
        assert_eq!(p.predict(&rows, 2).unwrap(), q.predict(&rows, 2).unwrap());
        // The network sees the standardised rows: a plain policy with the same weights differs.
        let plain = NavPolicy::new(l.clone(), &[16], "bc", 1).unwrap();
        assert_ne!(plain.predict(&rows, 2).unwrap(), q.predict(&rows, 2).unwrap());
        // Statistics of the wrong length are refused, naming the file.
        let json = crate::nn::sidecar(&path, ".json");
        let mut meta: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        meta["input_scale"] = serde_json::json!([1.0, 2.0]);
        std::fs::write(&json, meta.to_string()).unwrap();
        let e = format!("{:#}", NavPolicy::load(&path, &l).err().unwrap());
        assert!(e.contains("input_scale") && e.contains("nav.safetensors.json"), "{e}");
    }

    #[test]
    fn save_load_round_trip_and_mismatches_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("nav.safetensors");
        let p = NavPolicy::new(layout(), &[16], "bc", 1).unwrap();
        p.save(&path).unwrap();
        let row = vec![0.3; layout().input_dim()];
        let q = NavPolicy::load(&path, &layout()).unwrap();
        assert_eq!(p.predict(&row, 1).unwrap(), q.predict(&row, 1).unwrap());
        let mut other = layout();
        other.encoder = "e5-base".into();
        let e = NavPolicy::load(&path, &other).err().unwrap().to_string();
        assert!(e.contains("layout.encoder") && e.contains("e5-base"), "{e}");
        let mut other = layout();
        other.previous_goal = false;
        other.state_dim = STATE_DIM + 1;
        let e = NavPolicy::load(&path, &other).err().unwrap().to_string();
        assert!(e.contains("layout.state_dim"), "{e}");
        let mut other = layout();
        other.map_nx = 21;
        let e = NavPolicy::load(&path, &other).err().unwrap().to_string();
        assert!(e.contains("layout.map_nx"), "{e}");
        let mut other = layout();
        other.velocity = false;
        let e = NavPolicy::load(&path, &other).err().unwrap().to_string();
        assert!(e.contains("layout.velocity"), "{e}");
        // The robot-state inputs can be taken from the file (what `lure eval nav` does); the encoder cannot.
        let mine = super::super::obs::test_layout(false, false, false);
        let adopted = mine.with_state_inputs_of(&NavPolicy::read_meta(&path).unwrap().layout);
        assert_eq!(adopted, layout());
        NavPolicy::load(&path, &adopted).unwrap();
        let mut foreign = mine.clone();
        foreign.encoder = "e5-base".into();
        assert!(NavPolicy::load(&path, &foreign.with_state_inputs_of(&layout())).is_err());
        // ... which `load_with_own_state_inputs` does in one read.
        assert_eq!(NavPolicy::load_with_own_state_inputs(&path, &mine).unwrap().meta.layout, layout());
        let e = NavPolicy::load_with_own_state_inputs(&path, &foreign).err().unwrap().to_string();
        assert!(e.contains("layout.encoder"), "{e}");
        let e = NavPolicy::load(&dir.path().join("missing.safetensors"), &layout()).err().unwrap();
        assert!(format!("{e:#}").contains("missing.safetensors.json"), "{e:#}");
    }
}

//! Networks (candle, CPU): the actor-critic MLPs of the learned tracker, saved as safetensors.

mod adam;

pub use adam::Adam;

use candle_core::{DType, Device, Module, Result, Tensor, Var};
use candle_nn::{Linear, VarBuilder, VarMap, linear};

/// Fixes the thread counts candle reads, unless the environment already does; the command line calls it
/// first thing, before any thread exists (`std::env::set_var` is only sound then).
///
/// - `RAYON_NUM_THREADS`: candle 0.11 reads it on every matrix product and, when it is unset, counts the
///   physical cores by parsing `/proc/cpuinfo` each time. With the many small products of a rollout (a
///   policy step per 10 Hz tick) that parse took 43 % of an evaluation's wall time: `lure eval nav
///   --scenario go-there` 25.0 s unset, 14.3 s set, the same figures. It is set to the cores this process
///   may use, which is what rayon's pool uses when it is unset.
/// - `CANDLE_NUM_THREADS` = 1: candle's barrier pool spin-waits and fights the simulator's threads for
///   the cores.
pub fn set_thread_counts_unless_set() {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    for (key, value) in [("RAYON_NUM_THREADS", cores.to_string()), ("CANDLE_NUM_THREADS", "1".to_string())] {
        if std::env::var_os(key).is_none() {
            // SAFETY: called before this process has started any other thread (see above).
            unsafe { std::env::set_var(key, value) };
        }
    }
}

/// `path` with `suffix` appended: the files saved beside a network (`FILE.json`, `FILE.adam.safetensors`).
pub fn sidecar(path: &std::path::Path, suffix: &str) -> std::path::PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(suffix);
    std::path::PathBuf::from(s)
}

/// The variables of `varmap` sorted by name (the order optimisers and checkpoints use).
pub fn sorted_vars(varmap: &VarMap) -> Result<Vec<(String, Var)>> {
    let data = varmap.data().lock().map_err(|_| candle_core::Error::Msg("varmap lock".into()))?;
    let mut v: Vec<(String, Var)> = data.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(v)
}

/// Re-draws every variable of `varmap` from a seeded generator (candle's own initialisers are not
/// seeded): weights and biases uniform in +-1/sqrt(fan_in), as PyTorch's linear layers; variables whose
/// name contains `log_std` are left alone. Same seed, same network.
pub fn seeded_init(varmap: &VarMap, seed: u64) -> Result<()> {
    let data = varmap.data().lock().map_err(|_| candle_core::Error::Msg("varmap lock".into()))?;
    let mut names: Vec<&String> = data.keys().collect();
    names.sort();
    let mut rng = crate::rng::Rng::fork(seed, 0x5eed);
    // The fan-in of a layer's bias is its weight's.
    let fan_in = |name: &str| -> Option<usize> {
        let w = name.strip_suffix(".bias").map(|p| format!("{p}.weight")).unwrap_or_else(|| name.to_string());
        data.get(&w).and_then(|v| v.as_tensor().dims().get(1).copied())
    };
    for name in names {
        if name.contains("log_std") {
            continue;
        }
        let v = &data[name];
        let n = v.as_tensor().elem_count();
        let b = 1.0 / (fan_in(name).unwrap_or(1).max(1) as f32).sqrt();
        let values: Vec<f32> = (0..n).map(|_| rng.uniform(-b, b)).collect();
        v.set(&Tensor::from_vec(values, v.as_tensor().shape(), v.as_tensor().device())?)?;
    }
    Ok(())
}

/// A multilayer perceptron with ELU between layers.
pub struct Mlp {
    layers: Vec<Linear>,
}

impl Mlp {
    pub fn new(input: usize, hidden: &[usize], output: usize, vb: VarBuilder) -> Result<Self> {
        let mut layers = Vec::new();
        let mut width = input;
        for (i, h) in hidden.iter().enumerate() {
            layers.push(linear(width, *h, vb.pp(format!("l{i}")))?);
            width = *h;
        }
        layers.push(linear(width, output, vb.pp("out"))?);
        Ok(Self { layers })
    }

    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        self.forward_after_first(&self.first().forward(x)?)
    }

    /// The first layer (its weight is `[out, in]`).
    pub fn first(&self) -> &Linear {
        &self.layers[0]
    }

    /// The network from the first layer's output (before its activation) on: with [`Mlp::first`], a
    /// caller can take the first layer's gradient itself and spare autograd the gradient of the input
    /// (a matrix product the size of the first layer's, thrown away; see `nav::data::fit`).
    pub fn forward_after_first(&self, first_out: &Tensor) -> Result<Tensor> {
        let mut x = first_out.clone();
        for l in &self.layers[1..] {
            x = l.forward(&x.elu(1.0)?)?;
        }
        Ok(x)
    }
}

/// Gaussian policy and value function.
pub struct ActorCritic {
    pub varmap: VarMap,
    pub actor: Mlp,
    pub critic: Mlp,
    pub log_std: Var,
    pub obs_dim: usize,
    pub act_dim: usize,
}

impl ActorCritic {
    pub fn new(obs_dim: usize, act_dim: usize, hidden: &[usize], init_std: f32) -> Result<Self> {
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu);
        let actor = Mlp::new(obs_dim, hidden, act_dim, vb.pp("actor"))?;
        let critic = Mlp::new(obs_dim, hidden, 1, vb.pp("critic"))?;
        let log_std = vb.get_with_hints(act_dim, "log_std", candle_nn::Init::Const(f64::from(init_std.ln())))?;
        let log_std = varmap
            .all_vars()
            .into_iter()
            .find(|v| v.as_tensor().id() == log_std.id())
            .ok_or_else(|| candle_core::Error::Msg("log_std variable not found".into()))?;
        Ok(Self { varmap, actor, critic, log_std, obs_dim, act_dim })
    }

    /// Zeroes the actor's output layer, so the policy's mean action starts at 0: with a gait prior, the
    /// policy starts as the prior and learns corrections to it.
    pub fn zero_actor_output(&self) -> Result<()> {
        let data = self.varmap.data().lock().map_err(|_| candle_core::Error::Msg("varmap lock".into()))?;
        for name in ["actor.out.weight", "actor.out.bias"] {
            let v = data.get(name).ok_or_else(|| candle_core::Error::Msg(format!("no variable {name}")))?;
            v.set(&v.as_tensor().zeros_like()?)?;
        }
        Ok(())
    }
}

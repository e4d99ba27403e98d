//! The GAIL baseline (paper V-B): a discriminator learns to tell the demonstrated goal from the policy's
//! on the demonstrations' states, and the policy is updated adversarially to make its goals look
//! demonstrated (its goal is a deterministic output, so the update goes through the discriminator's
//! gradient, the non-saturating GAN loss), on the demonstrations' states and, from round 2, on the states
//! it visits itself when rolled out in the reconstructed scenes. It never regresses onto a label.

use super::data::{Dataset, loss};
use super::policy::NavPolicy;
use super::rollout::RolloutSetup;
use super::rounds::{EpisodeRef, Round, Split, on_policy, split_demonstrations};
use crate::nn::{Adam, Mlp};
use crate::rng::Rng;
use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};

/// The discriminator, a projection discriminator: D(s, g) = psi(s) + phi(s) . u(g), so that what it makes
/// of a goal depends on the state (an MLP over the concatenation of hundreds of state inputs and two goal
/// numbers learns the goals' marginal and little of their dependence on the state).
struct Discriminator {
    /// s -> [phi(s) (features), psi(s)].
    state: Mlp,
    /// g -> u(g) (features).
    goal: Mlp,
    features: usize,
}

impl Discriminator {
    fn new(d: usize, hidden: &[usize], features: usize, vb: VarBuilder) -> candle_core::Result<Self> {
        let features = features.max(1);
        Ok(Self {
            state: Mlp::new(d, hidden, features + 1, vb.pp("state"))?,
            goal: Mlp::new(2, &[features], features, vb.pp("goal"))?,
            features,
        })
    }

    /// Logits (n, 1) for standardised states `z` (n, d) and goals `g` (n, 2).
    fn forward(&self, z: &Tensor, g: &Tensor) -> candle_core::Result<Tensor> {
        let h = self.state.forward(z)?;
        let (phi, psi) = (h.narrow(1, 0, self.features)?, h.narrow(1, self.features, 1)?);
        (phi * self.goal.forward(g)?)?.sum_keepdim(1)? + psi
    }
}

/// log(1 + e^x), stable.
fn softplus(x: &Tensor) -> candle_core::Result<Tensor> {
    x.relu()? + ((x.abs()? * -1.0)?.exp()? + 1.0)?.log()?
}

fn rows_tensor(d: &Dataset, idx: &[usize]) -> candle_core::Result<Tensor> {
    let mut x = Vec::with_capacity(idx.len() * d.dim);
    for i in idx {
        x.extend_from_slice(&d.rows[i * d.dim..(i + 1) * d.dim]);
    }
    Tensor::from_slice(&x, (idx.len(), d.dim), &Device::Cpu)
}

fn labels_tensor(d: &Dataset, idx: &[usize]) -> candle_core::Result<Tensor> {
    let y: Vec<f32> = idx.iter().flat_map(|i| d.labels[*i]).collect();
    Tensor::from_slice(&y, (idx.len(), 2), &Device::Cpu)
}

fn sample(n: usize, k: usize, rng: &mut Rng) -> Vec<usize> {
    (0..k).map(|_| (rng.next_u64() % n.max(1) as u64) as usize).collect()
}

/// Trains a policy by GAIL on `episodes`.
pub fn train_gail(
    rs: &RolloutSetup,
    episodes: &[EpisodeRef],
    mut progress: impl FnMut(&Round),
) -> anyhow::Result<(NavPolicy, Vec<Round>)> {
    let cfg = rs.cfg;
    let d = rs.layout.input_dim();
    let mut policy = NavPolicy::new(rs.layout.clone(), &cfg.hidden, "gail", cfg.seed)?;
    let disc_map = VarMap::new();
    let vb = VarBuilder::from_varmap(&disc_map, DType::F32, &Device::Cpu);
    let disc = Discriminator::new(d, &cfg.hidden, cfg.gail_disc_features, vb.pp("disc"))
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    crate::nn::seeded_init(&disc_map, cfg.seed ^ 0xd15c).map_err(|e| anyhow::anyhow!("{e}"))?;
    let (pv, dv) = (crate::nn::sorted_vars(&policy.varmap)?, crate::nn::sorted_vars(&disc_map)?);
    let (mut adam_p, mut adam_d) = (Adam::new(cfg.learning_rate), Adam::new(cfg.learning_rate));
    let mut rng = Rng::fork(cfg.seed, 41);
    let t0 = std::time::Instant::now();
    let Split { demos: expert, val, train_eps, .. } = split_demonstrations(rs, episodes);
    anyhow::ensure!(!expert.is_empty(), "GAIL: no demonstrations to learn from");
    if cfg.normalize_inputs {
        policy.fit_normalization(&expert.rows, cfg.min_input_std)?;
    }
    // The states the policy is trained on: the demonstrations' and, from round 2, its own.
    let mut states = Dataset::new(d);
    states.extend(expert.clone());
    let mut rounds = vec![Round::untrained(loss(&policy, &val)?, f32::NAN)];
    for round in 0..cfg.dagger_iterations.max(1) {
        if round > 0 {
            // Its own states, as DAgger's rollouts without the expert (no labels used).
            states.extend(on_policy(rs, &policy, 0.0, &train_eps, 0.0, true, cfg.seed ^ ((round as u64) << 32))?.data);
            states.cap(cfg.max_rows, &mut rng);
        }
        let steps = (states.len() / cfg.batch.max(1)).max(1) * cfg.epochs;
        let mut gen_loss = 0.0;
        for _ in 0..steps {
            let b = cfg.batch.max(1);
            let ie = sample(expert.len(), b, &mut rng);
            let ip = sample(states.len(), b, &mut rng);
            let se = rows_tensor(&expert, &ie)?;
            let ge = labels_tensor(&expert, &ie)?;
            let sp = rows_tensor(&states, &ip)?;
            // Discriminator: the demonstrated goal 1, the policy's goal 0, both on the demonstrations' states
            // (standardised as the policy reads them). Judged on different states, it would tell the two apart
            // by the state alone, which the goal cannot change, and its slope in the goal would be noise.
            let ze = policy.standardize(&se)?;
            let ge_policy = policy.mlp.forward(&ze)?.detach();
            let le = disc.forward(&ze, &ge)?;
            let lp = disc.forward(&ze, &ge_policy)?;
            let ld = ((softplus(&(le * -1.0)?)?.mean_all()? + softplus(&lp)?.mean_all()?)? * 0.5)?;
            let grads = ld.backward()?;
            let gs: Vec<Option<Tensor>> = dv.iter().map(|(_, v)| grads.get(v.as_tensor()).cloned()).collect();
            adam_d.apply(&dv, &gs, 1.0)?;
            // Policy: make its goals look demonstrated on the demonstrations' states and on its own, with its
            // goals kept in the action space (within max_goal_m, as every demonstrated goal is): a
            // deterministic generator otherwise follows the discriminator's slope out to goals metres away.
            let z_all = Tensor::cat(&[&ze, &policy.standardize(&sp)?], 0)?;
            let gp = policy.mlp.forward(&z_all)?;
            let lg = softplus(&(disc.forward(&z_all, &gp)? * -1.0)?)?.mean_all()?;
            let beyond = (gp.sqr()?.sum_keepdim(1)?.sqrt()? - f64::from(cfg.max_goal_m))?.relu()?;
            let lg = (lg + (beyond.sqr()?.mean_all()? * f64::from(cfg.gail_goal_bound_weight))?)?;
            let grads = lg.backward()?;
            let gs: Vec<Option<Tensor>> = pv.iter().map(|(_, v)| grads.get(v.as_tensor()).cloned()).collect();
            let v = lg.to_scalar::<f32>()?;
            anyhow::ensure!(v.is_finite(), "GAIL: the loss is not finite (NaN)");
            adam_p.apply(&pv, &gs, 1.0)?;
            gen_loss = v;
        }
        let r = Round {
            round: round + 1,
            rows: states.len(),
            train_loss: gen_loss,
            val_loss: loss(&policy, &val)?,
            on_policy_val_loss: f32::NAN,
            held_share: f32::NAN,
            skipped_cues: 0,
            wall_s: t0.elapsed().as_secs_f64(),
            rollout_s: 0.0,
            fit_s: 0.0,
            validate_s: 0.0,
        };
        progress(&r);
        rounds.push(r);
    }
    Ok((policy, rounds))
}

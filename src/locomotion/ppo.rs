//! PPO (clipped surrogate, GAE) for the learned tracker, on candle (CPU), with Adam whose state is saved
//! with the weights so `--resume` continues where it stopped.

use super::env::TrackerEnv;
use super::obs::Mirror;
use crate::config::PpoConfig;
use crate::nn::ActorCritic;
pub use crate::nn::Adam;
use crate::rng::Rng;
use candle_core::{D, Device, Result, Tensor, Var};

const LN_2PI: f32 = 1.837_877;

/// One iteration's figures.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct IterStats {
    pub iteration: usize,
    pub mean_reward: f32,
    pub mean_episode_return: Option<f32>,
    pub value_loss: f32,
    pub surrogate: f32,
    pub action_std: f32,
    /// Wall time of the rollout (simulation and policy inference) and of the update, s.
    #[serde(default)]
    pub rollout_s: f32,
    #[serde(default)]
    pub update_s: f32,
    /// The obstacle curriculum's mean box level after the iteration.
    #[serde(default)]
    pub curriculum_level: f32,
    /// The symmetry loss: mean squared difference between the actor's mean action and the mirror of its
    /// action for the mirrored observation (0 when `symmetry_coef` is 0).
    #[serde(default)]
    pub symmetry: f32,
}

/// Samples from the Gaussian policy: (actions, log-probabilities, values) for `obs` (n x d).
pub fn act(ac: &ActorCritic, obs: &[f32], n: usize, rng: &mut Rng) -> Result<(Vec<f32>, Vec<f32>, Vec<f32>)> {
    let x = Tensor::from_slice(obs, (n, ac.obs_dim), &Device::Cpu)?;
    let mean = ac.actor.forward(&x)?.to_vec2::<f32>()?;
    let value = ac.critic.forward(&x)?.squeeze(1)?.to_vec1::<f32>()?;
    let log_std = ac.log_std.as_tensor().to_vec1::<f32>()?;
    let mut actions = Vec::with_capacity(n * ac.act_dim);
    let mut logp = Vec::with_capacity(n);
    for row in &mean {
        let mut lp = 0.0;
        for (j, m) in row.iter().enumerate() {
            let e = rng.normal();
            actions.push(m + log_std[j].exp() * e);
            lp += -0.5 * e * e - log_std[j] - 0.5 * LN_2PI;
        }
        logp.push(lp);
    }
    Ok((actions, logp, value))
}

/// Collects a rollout and updates the policy once. With `mirror` and `cfg.symmetry_coef` > 0 the actor's loss
/// gains `symmetry_coef` x the mean squared difference between pi(o) and mirror(pi(mirror(o))).
#[allow(clippy::too_many_arguments)]
pub fn iterate(
    ac: &ActorCritic,
    adam: &mut Adam,
    env: &mut TrackerEnv,
    steps: usize,
    cfg: &PpoConfig,
    mirror: Option<&Mirror>,
    rng: &mut Rng,
    iteration: usize,
) -> Result<IterStats> {
    let n = env.envs();
    let (d, a_dim) = (env.obs_dim, ac.act_dim);
    let mut obs = Vec::with_capacity(steps * n * d);
    let mut acts = Vec::with_capacity(steps * n * a_dim);
    let (mut logps, mut vals, mut rews, mut dones) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut finished = Vec::new();
    let t_rollout = std::time::Instant::now();
    for _ in 0..steps {
        let (a, lp, v) = act(ac, &env.obs, n, rng)?;
        obs.extend_from_slice(&env.obs);
        let out = env.step(&a);
        acts.extend(a);
        logps.extend(lp);
        vals.extend(v);
        rews.extend(out.rewards);
        dones.extend(out.dones);
        finished.extend(out.finished_returns);
    }
    let x_last = Tensor::from_slice(&env.obs, (n, d), &Device::Cpu)?;
    let last_v = ac.critic.forward(&x_last)?.squeeze(1)?.to_vec1::<f32>()?;
    // GAE.
    let total = steps * n;
    let mut adv = vec![0.0f32; total];
    for e in 0..n {
        let mut gae = 0.0;
        for t in (0..steps).rev() {
            let i = t * n + e;
            let not_done = if dones[i] { 0.0 } else { 1.0 };
            let next_v = if t + 1 < steps { vals[(t + 1) * n + e] } else { last_v[e] };
            let delta = rews[i] + cfg.gamma * next_v * not_done - vals[i];
            gae = delta + cfg.gamma * cfg.lambda * not_done * gae;
            adv[i] = gae;
        }
    }
    let returns: Vec<f32> = adv.iter().zip(&vals).map(|(a, v)| a + v).collect();
    let mean_adv = adv.iter().sum::<f32>() / total as f32;
    let std_adv = (adv.iter().map(|a| (a - mean_adv).powi(2)).sum::<f32>() / total as f32).sqrt().max(1e-6);
    let adv_n: Vec<f32> = adv.iter().map(|a| (a - mean_adv) / std_adv).collect();

    let rollout_s = t_rollout.elapsed().as_secs_f32();
    let t_update = std::time::Instant::now();
    let dev = Device::Cpu;
    let obs_t = Tensor::from_slice(&obs, (total, d), &dev)?;
    let act_t = Tensor::from_slice(&acts, (total, a_dim), &dev)?;
    let logp_t = Tensor::from_slice(&logps, total, &dev)?;
    let adv_t = Tensor::from_slice(&adv_n, total, &dev)?;
    let ret_t = Tensor::from_slice(&returns, total, &dev)?;
    let vars: Vec<(String, Var)> = crate::nn::sorted_vars(&ac.varmap)?;
    let mb = total / cfg.minibatches;
    let mirror_t = match mirror {
        Some(m) if cfg.symmetry_coef > 0.0 => Some((
            Tensor::from_slice(&m.obs_index, m.obs_index.len(), &dev)?,
            Tensor::from_slice(&m.obs_sign, (1, m.obs_sign.len()), &dev)?,
            Tensor::from_slice(&m.act_index, m.act_index.len(), &dev)?,
            Tensor::from_slice(&m.act_sign, (1, m.act_sign.len()), &dev)?,
        )),
        _ => None,
    };
    let (mut vloss_sum, mut surr_sum, mut sym_sum, mut count) = (0.0f32, 0.0f32, 0.0f32, 0);
    for _ in 0..cfg.epochs {
        let mut idx: Vec<u32> = (0..total as u32).collect();
        for k in (1..idx.len()).rev() {
            let j = (rng.next_u64() % (k as u64 + 1)) as usize;
            idx.swap(k, j);
        }
        for chunk in idx.chunks(mb.max(1)) {
            let ids = Tensor::from_slice(chunk, chunk.len(), &dev)?;
            let o = obs_t.index_select(&ids, 0)?;
            let a = act_t.index_select(&ids, 0)?;
            let lp_old = logp_t.index_select(&ids, 0)?;
            let ad = adv_t.index_select(&ids, 0)?;
            let rt = ret_t.index_select(&ids, 0)?;
            let mean = ac.actor.forward(&o)?;
            let log_std = ac.log_std.as_tensor();
            let z = a.sub(&mean)?.broadcast_div(&log_std.exp()?)?;
            let lp = ((z.sqr()? * -0.5)?.broadcast_sub(log_std)? - f64::from(0.5 * LN_2PI))?.sum(D::Minus1)?;
            let ratio = (lp - lp_old)?.exp()?;
            let s1 = (&ratio * &ad)?;
            let s2 = (ratio.clamp(1.0 - cfg.clip, 1.0 + cfg.clip)? * &ad)?;
            let surr = s1.minimum(&s2)?.mean_all()?;
            let v = ac.critic.forward(&o)?.squeeze(1)?;
            let vloss = (v - rt)?.sqr()?.mean_all()?;
            let entropy = (log_std.sum_all()? + f64::from(0.5 * (LN_2PI + 1.0) * a_dim as f32))?;
            let loss = ((vloss.clone() * f64::from(cfg.value_coef))? - &surr)?;
            let mut loss = (loss - (entropy * f64::from(cfg.entropy_coef))?)?;
            if let Some((oi, os, ai, asg)) = &mirror_t {
                let mirrored = ac.actor.forward(&o.index_select(oi, 1)?.broadcast_mul(os)?)?;
                let back = mirrored.index_select(ai, 1)?.broadcast_mul(asg)?;
                let sym = (&mean - back)?.sqr()?.mean_all()?;
                sym_sum += sym.to_scalar::<f32>()?;
                loss = (loss + (sym * f64::from(cfg.symmetry_coef))?)?;
            }
            let grads = loss.backward()?;
            let gs: Vec<Option<Tensor>> = vars.iter().map(|(_, v)| grads.get(v.as_tensor()).cloned()).collect();
            let mut norm2 = 0.0f32;
            for g in gs.iter().flatten() {
                norm2 += g.sqr()?.sum_all()?.to_scalar::<f32>()?;
            }
            let norm = norm2.sqrt();
            if !norm.is_finite() {
                return Err(candle_core::Error::Msg(format!("iteration {iteration}: gradient is not finite (NaN)")));
            }
            let scale = if norm > cfg.max_grad_norm { f64::from(cfg.max_grad_norm / norm) } else { 1.0 };
            adam.apply(&vars, &gs, scale)?;
            vloss_sum += vloss.to_scalar::<f32>()?;
            surr_sum += surr.to_scalar::<f32>()?;
            count += 1;
        }
    }
    let mean_reward = rews.iter().sum::<f32>() / total as f32;
    if !mean_reward.is_finite() {
        return Err(candle_core::Error::Msg(format!("iteration {iteration}: reward is not finite (NaN)")));
    }
    let log_std = ac.log_std.as_tensor().to_vec1::<f32>()?;
    Ok(IterStats {
        iteration,
        mean_reward,
        mean_episode_return: (!finished.is_empty()).then(|| finished.iter().sum::<f32>() / finished.len() as f32),
        value_loss: vloss_sum / count.max(1) as f32,
        surrogate: surr_sum / count.max(1) as f32,
        action_std: log_std.iter().map(|l| l.exp()).sum::<f32>() / log_std.len() as f32,
        rollout_s,
        update_s: t_update.elapsed().as_secs_f32(),
        curriculum_level: env.mean_level(),
        symmetry: sym_sum / count.max(1) as f32,
    })
}

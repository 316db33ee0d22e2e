//! PPO as rsl_rl does it (Schulman et al. 2017; rsl_rl `algorithms/ppo.py`):
//! Gaussian actor with a learned state-independent std, value critic, GAE,
//! clipped surrogate and clipped value loss, entropy bonus, global gradient-norm
//! clip, and the adaptive learning rate on a KL target. One iteration reads top
//! to bottom: [`Ppo::rollout`] → [`gae::advantages`] → [`Ppo::update`].
//!
//! Every random draw comes from one seeded [`SplitMix64`]; the environments step
//! in parallel but independently, so a seed gives the same bytes on any number of
//! threads, and a run resumed from a checkpoint ([`Ppo::save`], [`Ppo::load`])
//! continues exactly as the uninterrupted run.

pub mod gae;
pub mod normalizer;
pub mod point_mass;

use crate::learning::nn::{Adam, Mlp, Tape};
use crate::rng::SplitMix64;
use normalizer::Normalizer;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A batch of environments stepped together; finished episodes reset themselves.
pub trait VecEnv {
    /// Environments.
    fn num_envs(&self) -> usize;
    /// Observation size.
    fn obs_dim(&self) -> usize;
    /// Action size.
    fn act_dim(&self) -> usize;
    /// Writes every environment's observation (`num_envs × obs_dim`).
    fn observe(&self, out: &mut [f32]);
    /// Steps every environment with its action (`num_envs × act_dim`); writes the
    /// rewards, whether the episode ended (`done`) and whether it ended by the
    /// time limit (`timeout`, a subset of `done`). Ended episodes are reset, so
    /// the next [`VecEnv::observe`] shows the new episode's first observation.
    fn step(
        &mut self,
        actions: &[f32],
        rewards: &mut [f32],
        done: &mut [bool],
        timeout: &mut [bool],
    );
}

/// The hyper-parameters (`tab:exp-config` and rsl_rl's defaults).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PpoConfig {
    /// Parallel environments.
    pub num_envs: usize,
    /// Steps per environment per iteration.
    pub steps_per_env: usize,
    /// Passes over each rollout.
    pub epochs: usize,
    /// Minibatches per pass.
    pub minibatches: usize,
    /// Surrogate and value clip.
    pub clip: f32,
    /// Discount.
    pub gamma: f32,
    /// GAE λ.
    pub lambda: f32,
    /// Value-loss coefficient.
    pub value_coef: f32,
    /// Entropy coefficient.
    pub entropy_coef: f32,
    /// Global gradient-norm clip.
    pub max_grad_norm: f32,
    /// Initial learning rate.
    pub learning_rate: f32,
    /// KL target of the adaptive learning rate.
    pub desired_kl: f32,
    /// Learning-rate bounds.
    pub lr_bounds: (f32, f32),
    /// Initial action std.
    pub init_std: f32,
    /// Hidden widths of the actor.
    pub actor_hidden: Vec<usize>,
    /// Hidden widths of the critic.
    pub critic_hidden: Vec<usize>,
    /// Seed.
    pub seed: u64,
}

impl PpoConfig {
    /// The paper's settings: 4,096 environments × 24 steps, [512, 256, 128] ELU.
    pub fn paper() -> PpoConfig {
        PpoConfig {
            num_envs: 4096,
            steps_per_env: 24,
            epochs: 5,
            minibatches: 4,
            clip: 0.2,
            gamma: 0.99,
            lambda: 0.95,
            value_coef: 1.0,
            entropy_coef: 0.01,
            max_grad_norm: 1.0,
            learning_rate: 1e-3,
            desired_kl: 0.01,
            lr_bounds: (1e-5, 1e-2),
            init_std: 0.8,
            actor_hidden: vec![512, 256, 128],
            critic_hidden: vec![512, 256, 128],
            seed: 1,
        }
    }

    /// Sized for 2 cores: 64 environments × 24 steps (1,536 samples per
    /// iteration), the same update rule and networks.
    pub fn cpu() -> PpoConfig {
        PpoConfig {
            num_envs: 64,
            steps_per_env: 24,
            ..PpoConfig::paper()
        }
    }
}

/// What one iteration measured.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct IterationStats {
    /// Iteration number (from 1).
    pub iteration: u64,
    /// Mean reward per step.
    pub mean_reward: f32,
    /// Mean return of the episodes that ended this iteration (undiscounted).
    pub mean_episode_return: f32,
    /// Mean length of the episodes that ended, steps.
    pub mean_episode_length: f32,
    /// Episodes that ended.
    pub episodes: u64,
    /// Mean KL of the last epoch.
    pub kl: f32,
    /// Learning rate after the update.
    pub learning_rate: f32,
    /// Mean action std.
    pub action_std: f32,
    /// Surrogate loss (mean over minibatches).
    pub surrogate_loss: f32,
    /// Value loss.
    pub value_loss: f32,
    /// Seconds collecting.
    pub collect_s: f64,
    /// Seconds updating.
    pub update_s: f64,
}

/// The learner: actor, critic, log-std, optimiser, normaliser and generator.
#[derive(Clone, Debug)]
pub struct Ppo {
    /// Settings.
    pub config: PpoConfig,
    /// Actor shape.
    pub actor: Mlp,
    /// Critic shape.
    pub critic: Mlp,
    /// All parameters: actor, then log-std, then critic.
    pub params: Vec<f32>,
    /// The optimiser over `params`.
    pub adam: Adam,
    /// Current learning rate.
    pub learning_rate: f32,
    /// Observation normaliser.
    pub normalizer: Normalizer,
    /// The generator.
    pub rng: SplitMix64,
    /// Iterations done.
    pub iteration: u64,
    /// Running episode returns and lengths, per environment.
    episode: (Vec<f32>, Vec<u32>),
}

/// One rollout.
struct Rollout {
    obs: Vec<f32>,
    actions: Vec<f32>,
    logp: Vec<f32>,
    mu: Vec<f32>,
    values: Vec<f32>,
    rewards: Vec<f32>,
    dones: Vec<bool>,
    last_values: Vec<f32>,
}

const LN_2PI: f32 = 1.837_877_1;

impl Ppo {
    /// A fresh learner for an environment with these sizes.
    pub fn new(config: PpoConfig, obs_dim: usize, act_dim: usize) -> Ppo {
        let mut rng = SplitMix64::new(config.seed);
        let widths = |hidden: &[usize], out| {
            let mut w = vec![obs_dim];
            w.extend_from_slice(hidden);
            w.push(out);
            w
        };
        let actor = Mlp::new(&widths(&config.actor_hidden, act_dim));
        let critic = Mlp::new(&widths(&config.critic_hidden, 1));
        let mut params = actor.init(&mut rng, 0.01);
        params.extend(std::iter::repeat_n(config.init_std.ln(), act_dim));
        params.extend(critic.init(&mut rng, 1.0));
        let n = params.len();
        Ppo {
            learning_rate: config.learning_rate,
            episode: (vec![0.0; config.num_envs], vec![0; config.num_envs]),
            config,
            actor,
            critic,
            adam: Adam::new(n),
            params,
            normalizer: Normalizer::new(obs_dim),
            rng,
            iteration: 0,
        }
    }

    fn split(&self) -> (usize, usize) {
        let a = self.actor.param_count();
        (a, a + self.actor.n_out())
    }

    /// The actor's parameters.
    pub fn actor_params(&self) -> &[f32] {
        &self.params[..self.split().0]
    }

    /// Continues with other settings (same network widths): e.g. fine-tuning
    /// a checkpoint with more environments. The per-environment episode
    /// counters restart.
    pub fn reconfigure(&mut self, config: PpoConfig) {
        self.episode = (vec![0.0; config.num_envs], vec![0; config.num_envs]);
        self.config = config;
    }

    /// Sets every action dimension's std to `std` (the policy's log-std
    /// parameters to ln std, their optimiser moments to zero): fine-tuning a
    /// checkpoint with less exploration, so that what PPO reinforces is
    /// closer to the mean action the runtime runs.
    pub fn set_action_std(&mut self, std: f32) {
        let (a, b) = self.split();
        for i in a..b {
            self.params[i] = std.ln();
            self.adam.m[i] = 0.0;
            self.adam.v[i] = 0.0;
        }
    }

    /// The action std.
    pub fn action_std(&self) -> Vec<f32> {
        let (a, b) = self.split();
        self.params[a..b].iter().map(|l| l.exp()).collect()
    }

    fn normalized(&self, raw: &[f32]) -> Vec<f32> {
        let (mean, std) = self.normalizer.mean_std();
        let d = mean.len();
        let mut out = raw.to_vec();
        for row in out.chunks_exact_mut(d) {
            for i in 0..d {
                row[i] = (row[i] - mean[i]) / std[i];
            }
        }
        out
    }

    /// The actor's mean action for raw observations (`n × obs_dim`).
    pub fn act_mean(&self, raw_obs: &[f32]) -> Vec<f32> {
        let n = raw_obs.len() / self.actor.n_in();
        let mut tape = Tape::default();
        self.actor
            .forward(self.actor_params(), &self.normalized(raw_obs), n, &mut tape);
        tape.output
    }

    fn values(&self, obs: &[f32], n: usize) -> Vec<f32> {
        let (_, c) = self.split();
        let mut tape = Tape::default();
        self.critic.forward(&self.params[c..], obs, n, &mut tape);
        tape.output
    }

    /// Collects `steps_per_env` steps of every environment.
    fn rollout(&mut self, env: &mut impl VecEnv, stats: &mut IterationStats) -> Rollout {
        let (n, od, ad) = (env.num_envs(), env.obs_dim(), env.act_dim());
        let t_max = self.config.steps_per_env;
        let mut r = Rollout {
            obs: Vec::with_capacity(t_max * n * od),
            actions: Vec::with_capacity(t_max * n * ad),
            logp: Vec::with_capacity(t_max * n),
            mu: Vec::with_capacity(t_max * n * ad),
            values: Vec::with_capacity(t_max * n),
            rewards: vec![0.0; t_max * n],
            dones: vec![false; t_max * n],
            last_values: Vec::new(),
        };
        let mut raw = vec![0.0f32; n * od];
        let (mut rew, mut done, mut timeout) = (vec![0.0; n], vec![false; n], vec![false; n]);
        let std = self.action_std();
        let log_std: f32 = std.iter().map(|s| s.ln()).sum();
        let (mut ep_ret, mut ep_len, mut episodes) = (0.0f64, 0.0f64, 0u64);
        let mut reward_sum = 0.0f64;
        for t in 0..t_max {
            env.observe(&mut raw);
            self.normalizer.update(&raw);
            let obs = self.normalized(&raw);
            let mut tape = Tape::default();
            self.actor.forward(self.actor_params(), &obs, n, &mut tape);
            let mu = tape.output;
            let values = self.values(&obs, n);
            let mut actions = vec![0.0f32; n * ad];
            for i in 0..n {
                let mut lp = -log_std - 0.5 * LN_2PI * ad as f32;
                for j in 0..ad {
                    let eps = self.rng.normal() as f32;
                    actions[i * ad + j] = mu[i * ad + j] + std[j] * eps;
                    lp -= 0.5 * eps * eps;
                }
                r.logp.push(lp);
            }
            env.step(&actions, &mut rew, &mut done, &mut timeout);
            for i in 0..n {
                // Time-outs bootstrap from the value of the state they ended in.
                let mut reward = rew[i];
                if timeout[i] {
                    reward += self.config.gamma * values[i];
                }
                r.rewards[t * n + i] = reward;
                r.dones[t * n + i] = done[i];
                reward_sum += rew[i] as f64;
                self.episode.0[i] += rew[i];
                self.episode.1[i] += 1;
                if done[i] {
                    ep_ret += self.episode.0[i] as f64;
                    ep_len += self.episode.1[i] as f64;
                    episodes += 1;
                    self.episode.0[i] = 0.0;
                    self.episode.1[i] = 0;
                }
            }
            r.obs.extend_from_slice(&obs);
            r.actions.extend_from_slice(&actions);
            r.mu.extend_from_slice(&mu);
            r.values.extend_from_slice(&values);
        }
        env.observe(&mut raw);
        let obs = self.normalized(&raw);
        r.last_values = self.values(&obs, n);
        stats.mean_reward = (reward_sum / (t_max * n) as f64) as f32;
        stats.episodes = episodes;
        if episodes > 0 {
            stats.mean_episode_return = (ep_ret / episodes as f64) as f32;
            stats.mean_episode_length = (ep_len / episodes as f64) as f32;
        }
        r
    }

    /// The PPO update on one rollout; returns (mean surrogate, mean value loss, last KL).
    fn update(&mut self, r: &Rollout) -> (f32, f32, f32) {
        let cfg = self.config.clone();
        let n = cfg.num_envs;
        let (ad, od) = (self.actor.n_out(), self.actor.n_in());
        let (mut adv, ret) = gae::advantages(
            &r.rewards,
            &r.values,
            &r.dones,
            &r.last_values,
            n,
            cfg.gamma,
            cfg.lambda,
        );
        let total = adv.len();
        let mean = adv.iter().map(|a| *a as f64).sum::<f64>() / total as f64;
        let var = adv.iter().map(|a| (*a as f64 - mean).powi(2)).sum::<f64>()
            / (total as f64 - 1.0).max(1.0);
        let sd = var.sqrt() as f32 + 1e-8;
        adv.iter_mut().for_each(|a| *a = (*a - mean as f32) / sd);
        // One permutation, reused for every epoch (rsl_rl).
        let mut perm: Vec<usize> = (0..total).collect();
        for i in (1..total).rev() {
            perm.swap(i, self.rng.below(i + 1));
        }
        let mb = total / cfg.minibatches;
        let (pa, pb) = self.split();
        let (mut sur_sum, mut val_sum, mut count, mut kl_last) = (0.0f64, 0.0f64, 0usize, 0.0f32);
        let old_std: Vec<f32> = self.action_std();
        let (mut at, mut ct) = (Tape::default(), Tape::default());
        for _ in 0..cfg.epochs {
            for m in 0..cfg.minibatches {
                let idx = &perm[m * mb..(m + 1) * mb];
                let mut obs = Vec::with_capacity(mb * od);
                for &i in idx {
                    obs.extend_from_slice(&r.obs[i * od..(i + 1) * od]);
                }
                self.actor.forward(&self.params[..pa], &obs, mb, &mut at);
                self.critic.forward(&self.params[pb..], &obs, mb, &mut ct);
                let log_std: Vec<f32> = self.params[pa..pb].to_vec();
                let std: Vec<f32> = log_std.iter().map(|l| l.exp()).collect();
                // KL(old ‖ new), then the adaptive learning rate (before the step).
                // Per action: ln(σ/σ_old) − ½ + (σ_old² + d²)/(2σ²), the log once per action.
                let log_ratio: Vec<f32> = (0..ad).map(|j| (std[j] / old_std[j]).ln()).collect();
                let mut kl = 0.0f64;
                for (k, &i) in idx.iter().enumerate() {
                    for j in 0..ad {
                        let d = r.mu[i * ad + j] - at.output[k * ad + j];
                        kl += (log_ratio[j]
                            + (old_std[j] * old_std[j] + d * d) / (2.0 * std[j] * std[j])
                            - 0.5) as f64;
                    }
                }
                let kl = (kl / mb as f64) as f32;
                kl_last = kl;
                if kl > 2.0 * cfg.desired_kl {
                    self.learning_rate = (self.learning_rate / 1.5).max(cfg.lr_bounds.0);
                } else if kl < cfg.desired_kl / 2.0 && kl > 0.0 {
                    self.learning_rate = (self.learning_rate * 1.5).min(cfg.lr_bounds.1);
                }
                // Gradients of L_s + c_v L_v − c_e H.
                let mut d_mu = vec![0.0f32; mb * ad];
                let mut d_logstd = vec![-cfg.entropy_coef; ad];
                let mut d_v = vec![0.0f32; mb];
                let (mut sur, mut vl) = (0.0f64, 0.0f64);
                for (k, &i) in idx.iter().enumerate() {
                    let mut lp = -0.5 * LN_2PI * ad as f32;
                    for j in 0..ad {
                        let z = (r.actions[i * ad + j] - at.output[k * ad + j]) / std[j];
                        lp -= log_std[j] + 0.5 * z * z;
                    }
                    let ratio = (lp - r.logp[i]).exp();
                    let a = adv[i];
                    let clipped = ratio.clamp(1.0 - cfg.clip, 1.0 + cfg.clip);
                    let (u, c) = (-a * ratio, -a * clipped);
                    sur += u.max(c) as f64;
                    if u >= c {
                        // d(−A r)/d logp = −A r
                        let g = -a * ratio / mb as f32;
                        for j in 0..ad {
                            let diff = r.actions[i * ad + j] - at.output[k * ad + j];
                            let s2 = std[j] * std[j];
                            d_mu[k * ad + j] += g * diff / s2;
                            d_logstd[j] += g * (diff * diff / s2 - 1.0);
                        }
                    }
                    let v = ct.output[k];
                    let v_old = r.values[i];
                    let dv = (v - v_old).clamp(-cfg.clip, cfg.clip);
                    let v_clip = v_old + dv;
                    let (eu, ec) = ((v - ret[i]).powi(2), (v_clip - ret[i]).powi(2));
                    vl += eu.max(ec) as f64;
                    let s = cfg.value_coef / mb as f32;
                    d_v[k] = if eu >= ec {
                        2.0 * (v - ret[i]) * s
                    } else if (v - v_old).abs() < cfg.clip {
                        2.0 * (v_clip - ret[i]) * s
                    } else {
                        0.0
                    };
                }
                let mut grad = vec![0.0f32; self.params.len()];
                self.actor
                    .backward(&self.params[..pa], &mut at, &d_mu, &mut grad[..pa]);
                grad[pa..pb].copy_from_slice(&d_logstd);
                self.critic
                    .backward(&self.params[pb..], &mut ct, &d_v, &mut grad[pb..]);
                // rsl_rl clips the actor's and the critic's gradients separately,
                // so a large value gradient cannot starve the policy's step.
                clip_norm(&mut grad[..pb], cfg.max_grad_norm);
                clip_norm(&mut grad[pb..], cfg.max_grad_norm);
                self.adam.step(
                    &mut self.params,
                    &mut grad,
                    self.learning_rate,
                    f32::INFINITY,
                );
                sur_sum += sur / mb as f64;
                val_sum += vl / mb as f64;
                count += 1;
            }
        }
        (
            (sur_sum / count as f64) as f32,
            (val_sum / count as f64) as f32,
            kl_last,
        )
    }

    /// One iteration: rollout, advantages, update.
    pub fn iterate(&mut self, env: &mut impl VecEnv) -> IterationStats {
        assert_eq!(env.num_envs(), self.config.num_envs, "environment count");
        let mut stats = IterationStats::default();
        let t0 = std::time::Instant::now();
        let rollout = self.rollout(env, &mut stats);
        stats.collect_s = t0.elapsed().as_secs_f64();
        let t1 = std::time::Instant::now();
        let (sur, val, kl) = self.update(&rollout);
        stats.update_s = t1.elapsed().as_secs_f64();
        self.iteration += 1;
        stats.iteration = self.iteration;
        stats.surrogate_loss = sur;
        stats.value_loss = val;
        stats.kl = kl;
        stats.learning_rate = self.learning_rate;
        let s = self.action_std();
        stats.action_std = s.iter().sum::<f32>() / s.len() as f32;
        stats
    }

    /// Writes a checkpoint atomically ([`crate::files::durable::write_atomic`]).
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        let header = Checkpoint {
            config: self.config.clone(),
            actor: self.actor.clone(),
            critic: self.critic.clone(),
            learning_rate: self.learning_rate,
            normalizer: self.normalizer.clone(),
            rng: self.rng,
            iteration: self.iteration,
            adam_t: self.adam.t,
            episode_returns: self.episode.0.clone(),
            episode_lengths: self.episode.1.clone(),
            n_params: self.params.len(),
        };
        let json = serde_json::to_vec(&header).map_err(std::io::Error::other)?;
        let mut bytes = Vec::with_capacity(16 + json.len() + 12 * self.params.len());
        bytes.extend_from_slice(CHECKPOINT_MAGIC);
        bytes.extend_from_slice(&(json.len() as u64).to_le_bytes());
        bytes.extend_from_slice(&json);
        for v in [&self.params, &self.adam.m, &self.adam.v] {
            for x in v.iter() {
                bytes.extend_from_slice(&x.to_le_bytes());
            }
        }
        crate::files::durable::write_atomic(path, &bytes)
    }

    /// Reads a checkpoint written by [`Ppo::save`].
    pub fn load(path: &Path) -> Result<Ppo, CheckpointError> {
        let bytes = std::fs::read(path).map_err(|e| CheckpointError {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        Ppo::from_bytes(&bytes, path)
    }

    /// Reads a checkpoint already in memory (`path` names it in errors).
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Ppo, CheckpointError> {
        let err = |reason: String| CheckpointError {
            path: path.display().to_string(),
            reason,
        };
        if bytes.len() < 16 || &bytes[..8] != CHECKPOINT_MAGIC {
            return Err(err("not a bk-train checkpoint (bad magic)".into()));
        }
        let hl = u64::from_le_bytes(bytes[8..16].try_into().expect("8 bytes"));
        let json = usize::try_from(hl)
            .ok()
            .and_then(|hl| bytes.get(16..16usize.checked_add(hl)?))
            .ok_or_else(|| {
                err(format!(
                    "truncated: a header of {hl} bytes announced, {} in the file",
                    bytes.len() - 16
                ))
            })?;
        let h: Checkpoint =
            serde_json::from_slice(json).map_err(|e| err(format!("header: {e}")))?;
        let body = &bytes[16 + json.len()..];
        if Some(body.len()) != h.n_params.checked_mul(12) {
            return Err(err(format!(
                "truncated: {} bytes of parameters and moments, expected 12 × {}",
                body.len(),
                h.n_params
            )));
        }
        let floats: Vec<f32> = body
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")))
            .collect();
        let n = h.n_params;
        let mut adam = Adam::new(n);
        adam.m = floats[n..2 * n].to_vec();
        adam.v = floats[2 * n..].to_vec();
        adam.t = h.adam_t;
        Ok(Ppo {
            config: h.config,
            actor: h.actor,
            critic: h.critic,
            params: floats[..n].to_vec(),
            adam,
            learning_rate: h.learning_rate,
            normalizer: h.normalizer,
            rng: h.rng,
            iteration: h.iteration,
            episode: (h.episode_returns, h.episode_lengths),
        })
    }
}

/// Scales `g` to L2 norm at most `max` (non-finite norms left alone: Adam then
/// steps on them and the run shows it).
fn clip_norm(g: &mut [f32], max: f32) {
    let norm = g.iter().map(|x| (*x as f64).powi(2)).sum::<f64>().sqrt() as f32;
    if norm > max && norm.is_finite() {
        let s = max / (norm + 1e-6);
        g.iter_mut().for_each(|x| *x *= s);
    }
}

const CHECKPOINT_MAGIC: &[u8; 8] = b"BKPPO\0\0\x01";

#[derive(Serialize, Deserialize)]
struct Checkpoint {
    config: PpoConfig,
    actor: Mlp,
    critic: Mlp,
    learning_rate: f32,
    normalizer: Normalizer,
    rng: SplitMix64,
    iteration: u64,
    adam_t: u64,
    episode_returns: Vec<f32>,
    episode_lengths: Vec<u32>,
    n_params: usize,
}

/// A checkpoint that cannot be read.
#[derive(Debug, thiserror::Error)]
#[error("checkpoint {path}: {reason}")]
pub struct CheckpointError {
    /// File.
    pub path: String,
    /// What is wrong.
    pub reason: String,
}

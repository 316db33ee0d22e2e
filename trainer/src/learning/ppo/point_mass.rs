//! A small continuous-control task for testing PPO: a point mass in the plane
//! pushed towards a random target. Observation: position, velocity, target (6);
//! action: force (2, clipped to ±1); reward `−|p − g| − 0.01 |a|²` per step;
//! episodes of 50 steps (time-outs).

use super::VecEnv;
use crate::rng::SplitMix64;

/// A batch of point masses.
pub struct PointMass {
    state: Vec<[f32; 6]>,
    steps: Vec<u32>,
    rng: SplitMix64,
}

const DT: f32 = 0.1;
const HORIZON: u32 = 50;

impl PointMass {
    /// `n` point masses, seeded.
    pub fn new(n: usize, seed: u64) -> PointMass {
        let mut rng = SplitMix64::new(seed);
        let state = (0..n).map(|_| Self::reset_one(&mut rng)).collect();
        PointMass {
            state,
            steps: vec![0; n],
            rng,
        }
    }

    fn reset_one(rng: &mut SplitMix64) -> [f32; 6] {
        let mut u = || (2.0 * rng.uniform() - 1.0) as f32;
        [u(), u(), 0.0, 0.0, u(), u()]
    }
}

impl VecEnv for PointMass {
    fn num_envs(&self) -> usize {
        self.state.len()
    }
    fn obs_dim(&self) -> usize {
        6
    }
    fn act_dim(&self) -> usize {
        2
    }
    fn observe(&self, out: &mut [f32]) {
        for (o, s) in out.chunks_exact_mut(6).zip(&self.state) {
            o.copy_from_slice(s);
        }
    }
    fn step(
        &mut self,
        actions: &[f32],
        rewards: &mut [f32],
        done: &mut [bool],
        timeout: &mut [bool],
    ) {
        for i in 0..self.state.len() {
            let s = &mut self.state[i];
            let a = [
                actions[2 * i].clamp(-1.0, 1.0),
                actions[2 * i + 1].clamp(-1.0, 1.0),
            ];
            s[2] = 0.9 * s[2] + a[0] * DT * 5.0;
            s[3] = 0.9 * s[3] + a[1] * DT * 5.0;
            s[0] += s[2] * DT;
            s[1] += s[3] * DT;
            let d = ((s[0] - s[4]).powi(2) + (s[1] - s[5]).powi(2)).sqrt();
            rewards[i] = -d - 0.01 * (a[0] * a[0] + a[1] * a[1]);
            self.steps[i] += 1;
            let end = self.steps[i] >= HORIZON;
            done[i] = end;
            timeout[i] = end;
            if end {
                *s = Self::reset_one(&mut self.rng);
                self.steps[i] = 0;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Ppo, PpoConfig};
    use super::*;

    fn small() -> PpoConfig {
        PpoConfig {
            num_envs: 32,
            steps_per_env: 50,
            actor_hidden: vec![32, 32],
            critic_hidden: vec![32, 32],
            init_std: 0.8,
            seed: 7,
            ..PpoConfig::paper()
        }
    }

    #[test]
    fn ppo_learns_to_reach_the_target() {
        let mut env = PointMass::new(32, 1);
        let mut ppo = Ppo::new(small(), 6, 2);
        let first = ppo.iterate(&mut env).mean_reward;
        let mut last = first;
        for _ in 0..59 {
            last = ppo.iterate(&mut env).mean_reward;
        }
        // A random policy stays about 1 m away (reward ≈ −1.0 per step); a
        // learned one closes in within a few steps of each 50-step episode.
        println!("mean reward per step: first {first}, after 60 iterations {last}");
        assert!(first < -0.8, "first {first}");
        assert!(last > -0.45, "after 60 iterations: {last} (first {first})");
    }

    #[test]
    fn set_action_std_resets_only_the_log_std_and_its_moments() {
        let mut env = PointMass::new(32, 5);
        let mut ppo = Ppo::new(small(), 6, 2);
        ppo.iterate(&mut env);
        let before = ppo.params.clone();
        let (m, v) = (ppo.adam.m.clone(), ppo.adam.v.clone());
        let a = ppo.actor.param_count();
        assert!(ppo.action_std().iter().all(|s| (s - 0.8).abs() > 1e-6));
        ppo.set_action_std(0.25);
        let std = ppo.action_std();
        assert_eq!(std.len(), 2);
        assert!(std.iter().all(|s| (s - 0.25).abs() < 1e-6), "{std:?}");
        for i in 0..ppo.params.len() {
            if (a..a + 2).contains(&i) {
                assert_eq!((ppo.adam.m[i], ppo.adam.v[i]), (0.0, 0.0));
            } else {
                assert_eq!(ppo.params[i], before[i]);
                assert_eq!((ppo.adam.m[i], ppo.adam.v[i]), (m[i], v[i]));
            }
        }
        // it trains on from there: the next update moves the std a little
        ppo.iterate(&mut env);
        assert!(ppo.action_std().iter().all(|s| (s - 0.25).abs() < 0.05));
    }

    #[test]
    fn resume_gives_the_same_bytes() {
        let dir = std::env::temp_dir().join(format!("bk-ppo-resume-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let ck = dir.join("ck.bkppo");
        // straight: 4 iterations
        let mut env = PointMass::new(32, 3);
        let mut a = Ppo::new(small(), 6, 2);
        for _ in 0..4 {
            a.iterate(&mut env);
        }
        // interrupted: 2, save, load, 2 (the environment is rebuilt the same way
        // and replayed to the same point: its state is not part of the learner)
        let mut env2 = PointMass::new(32, 3);
        let mut b = Ppo::new(small(), 6, 2);
        for _ in 0..2 {
            b.iterate(&mut env2);
        }
        b.save(&ck).unwrap();
        let mut c = Ppo::load(&ck).unwrap();
        for _ in 0..2 {
            c.iterate(&mut env2);
        }
        assert_eq!(a.params, c.params);
        assert_eq!(a.adam, c.adam);
        assert_eq!(a.rng, c.rng);
        assert_eq!(a.normalizer, c.normalizer);
        assert!(Ppo::load(&dir.join("missing")).is_err());
        std::fs::write(dir.join("bad"), b"nope").unwrap();
        let e = Ppo::load(&dir.join("bad")).unwrap_err().to_string();
        assert!(e.contains("bad magic"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

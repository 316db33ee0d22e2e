//! Generalised advantage estimation (Schulman et al. 2016), as rsl_rl computes
//! it: `δ_t = r_t + γ (1 − d_t) V_{t+1} − V_t`, `A_t = δ_t + γ λ (1 − d_t) A_{t+1}`,
//! returns `R_t = A_t + V_t`. Time-outs are not failures: the rollout adds
//! `γ V(s_t)` to the reward of a step that timed out (bootstrapping), before this.

/// Advantages and returns for `steps × envs` values (step-major), given the
/// value of the observation after the last step.
pub fn advantages(
    rewards: &[f32],
    values: &[f32],
    dones: &[bool],
    last_values: &[f32],
    envs: usize,
    gamma: f32,
    lambda: f32,
) -> (Vec<f32>, Vec<f32>) {
    let steps = rewards.len() / envs;
    let mut adv = vec![0.0f32; rewards.len()];
    let mut ret = vec![0.0f32; rewards.len()];
    for (e, &last) in last_values.iter().enumerate().take(envs) {
        let mut next_adv = 0.0f32;
        let mut next_value = last;
        for t in (0..steps).rev() {
            let i = t * envs + e;
            let not_done = if dones[i] { 0.0 } else { 1.0 };
            let delta = rewards[i] + gamma * not_done * next_value - values[i];
            next_adv = delta + gamma * lambda * not_done * next_adv;
            adv[i] = next_adv;
            ret[i] = next_adv + values[i];
            next_value = values[i];
        }
    }
    (adv, ret)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hand_computed_rollout() {
        // One env, three steps, γ = 0.5, λ = 0.5, episode ends after step 1.
        let rewards = [1.0, 2.0, 3.0];
        let values = [0.5, 1.0, 2.0];
        let dones = [false, true, false];
        let (adv, ret) = advantages(&rewards, &values, &dones, &[4.0], 1, 0.5, 0.5);
        // t = 2: δ = 3 + 0.5·4 − 2 = 3;            A = 3
        // t = 1: δ = 2 + 0 − 1 = 1 (done);          A = 1
        // t = 0: δ = 1 + 0.5·1.0 − 0.5 = 1;         A = 1 + 0.25·1 = 1.25
        assert_eq!(adv, vec![1.25, 1.0, 3.0]);
        assert_eq!(ret, vec![1.75, 2.0, 5.0]);
    }

    #[test]
    fn envs_are_independent_and_step_major() {
        // Two envs interleaved: env 1 has zero rewards and values.
        let rewards = [1.0, 0.0, 1.0, 0.0];
        let values = [0.0; 4];
        let dones = [false; 4];
        let (adv, _) = advantages(&rewards, &values, &dones, &[0.0, 0.0], 2, 1.0, 1.0);
        assert_eq!(adv, vec![2.0, 0.0, 1.0, 0.0]);
    }
}

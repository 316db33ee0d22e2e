"""Anchor for the PPO minibatch update: PyTorch on the CPU (what rsl_rl runs
on), the same networks (actor and critic 105-512-256-128-{23,1}, ELU), the same
loss (clipped surrogate, clipped value loss, entropy bonus), gradient-norm clip
per network and Adam, on one 4,096-sample minibatch, as `--bench nn` times ours.

Usage: python3 bench/torch_ppo.py [THREADS]
Prints: `pytorch X minibatch update (T threads): median M ms`.
"""
import sys
import time

import torch
from torch import nn


def mlp(out):
    return nn.Sequential(
        nn.Linear(105, 512), nn.ELU(), nn.Linear(512, 256), nn.ELU(),
        nn.Linear(256, 128), nn.ELU(), nn.Linear(128, out))


def main():
    threads = int(sys.argv[1]) if len(sys.argv) > 1 else 2
    torch.set_num_threads(threads)
    torch.manual_seed(1)
    actor, critic = mlp(23), mlp(1)
    log_std = nn.Parameter(torch.zeros(23))
    params = list(actor.parameters()) + [log_std] + list(critic.parameters())
    opt = torch.optim.Adam(params, lr=1e-4)
    b = 4096
    obs = torch.randn(b, 105)
    actions = torch.randn(b, 23)
    old_logp = torch.randn(b)
    adv = torch.randn(b)
    ret = torch.randn(b)
    old_v = torch.randn(b)
    times = []
    for _ in range(12):
        t0 = time.perf_counter()
        mu = actor(obs)
        dist = torch.distributions.Normal(mu, log_std.exp())
        logp = dist.log_prob(actions).sum(-1)
        ratio = torch.exp(logp - old_logp)
        surrogate = torch.max(-adv * ratio, -adv * ratio.clamp(0.8, 1.2)).mean()
        v = critic(obs).squeeze(-1)
        v_clip = old_v + (v - old_v).clamp(-0.2, 0.2)
        value_loss = torch.max((v - ret) ** 2, (v_clip - ret) ** 2).mean()
        loss = surrogate + value_loss - 0.01 * dist.entropy().sum(-1).mean()
        opt.zero_grad()
        loss.backward()
        nn.utils.clip_grad_norm_(list(actor.parameters()) + [log_std], 1.0)
        nn.utils.clip_grad_norm_(critic.parameters(), 1.0)
        opt.step()
        times.append((time.perf_counter() - t0) * 1e3)
    times = sorted(times[2:])
    print(f"pytorch {torch.__version__} minibatch update ({threads} threads): median {times[len(times) // 2]:.1f} ms")


if __name__ == "__main__":
    main()

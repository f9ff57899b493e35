"""Is the 4 km arena hard for a model trained in the 2.5 km one because its observations are in units
of the arena side? Observations divide positions and distances by L (``env/observation.py``), so
the same 500 m reads 0.2 in a 2.5 km arena and 0.125 in a 4 km one. This plays a model on a
preset with its observations as they are and rescaled to the units of a ``--scale`` m arena
(every length times L / scale; clipped to [-1, 1] or not), and prints:

* the actor's success and share of episodes catching 0 / 1 / ... targets (100 episodes, seeded as
  training-time evaluations are);
* how well the critic's first Q head predicts the discounted return that followed, in the same
  episodes played with the training-time exploration noise (mean, RMSE and correlation over the
  steps before 100, so that the time limit cuts little of the returns).

    python benchmarks/arena_scale.py results/arena-curriculum/gcmsa/roundup-6v2_4/checkpoints/rl_model_600000_steps.zip

Used in docs/results.md ("roundup-6v2").
"""

from __future__ import annotations

import argparse

import numpy as np
import torch as th
from zero_shot_transfer import catches

from sb3_roundup import GCMSA
from sb3_roundup.env.config import make_config
from sb3_roundup.env.core import RoundupCore
from sb3_roundup.env.observation import ObservationLayout
from sb3_roundup.evaluation import model_policy


def rescaled(obs: np.ndarray, layout: ObservationLayout, ratio: float, clip: bool) -> np.ndarray:
    """Observations ``(..., size)`` with every length (positions, offsets, distances, radii) times ``ratio``."""
    out = np.array(obs, dtype=np.float32)
    lengths = [(layout.own, [0, 1]), (layout.walls, [0, 1, 2, 3])]
    lengths += [(layout.targets, [0, 1, 2]), (layout.teammates, [0, 1, 2]), (layout.obstacles, [0, 1, 2, 3])]
    for block, fields in lengths:
        block.take(out)[..., fields] *= ratio
    return np.clip(out, -1.0, 1.0) if clip else out


def critic_fit(model: GCMSA, config, view, episodes: int = 64, noise: float = 0.187) -> str:
    """Mean return, mean Q, RMSE and correlation of Q_i(o, a) against the discounted return that followed."""
    core = RoundupCore(config, episodes)
    core.reset_arenas(range(episodes), seeds=[5000 + k for k in range(episodes)])
    rng = np.random.default_rng(0)
    steps, running = [], np.ones(episodes, dtype=bool)
    for _ in range(config.max_steps):
        obs = view(core.observations())
        with th.no_grad():
            actions = model.actor(th.as_tensor(obs), extras=False).actions.numpy()
        actions = np.clip(actions + rng.normal(0.0, noise, actions.shape), -1, 1).astype(np.float32)
        result = core.step(actions.reshape(episodes, config.n_uavs).astype(np.float64))
        steps.append((obs, actions, np.asarray(result.rewards).reshape(episodes, config.n_uavs), running.copy()))
        running &= ~(result.terminated | result.truncated)
        if not running.any():
            break
    returns, following = [], np.zeros((episodes, config.n_uavs))
    for *_, rewards, alive in reversed(steps):
        following = np.where(alive[:, None], rewards + model.gamma * following, 0.0)
        returns.append(following)
    returns.reverse()
    q_all, g_all = [], []
    for t in range(0, min(len(steps), 100), 5):
        obs, actions, _, alive = steps[t]
        with th.no_grad():
            q = model.critic(th.as_tensor(obs[alive]), th.as_tensor(actions[alive]), extras=False).q_values[0]
        q_all.append(q.numpy().ravel())
        g_all.append(returns[t][alive].ravel())
    q, g = np.concatenate(q_all), np.concatenate(g_all)
    rmse, corr = np.sqrt(np.mean((q - g) ** 2)), np.corrcoef(q, g)[0, 1]
    return f"{g.mean():.1f} | {q.mean():.1f} | {rmse:.1f} | {corr:.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("model", help="a saved GCMSA model (.zip) with its critic")
    parser.add_argument("--env", default="roundup-6v2")
    parser.add_argument("--arenas", type=float, nargs="+", default=[2500.0, 4000.0], help="arena sides to play, m")
    parser.add_argument("--scale", type=float, default=2500.0, help="the arena side whose units the rescaled rows use, m")
    args = parser.parse_args()
    model = GCMSA.load(args.model, device="cpu")
    model.policy.set_training_mode(False)
    print(f"{args.model} ({model.num_timesteps:,} agent-steps) on {args.env}")
    print("| arena | observations | caught 0 / 1 / ... | success | mean return | mean Q | RMSE | correlation |")
    print("|---|---|---|---:|---:|---:|---:|---:|")
    for arena in args.arenas:
        config = make_config(args.env, arena_size=arena)
        layout = ObservationLayout.build(config.n_uavs, config.n_targets, config.n_obstacles)
        views = {"as they are": lambda obs: obs}
        if arena != args.scale:
            for clip in (False, True):
                label = f"in {args.scale:.0f} m units{', clipped' if clip else ''}"
                ratio = arena / args.scale
                views[label] = lambda obs, clip=clip, layout=layout, ratio=ratio: rescaled(obs, layout, ratio, clip)
        for label, view in views.items():
            policy = model_policy(model)
            caught, _, _ = catches(config, lambda obs, view=view, policy=policy: policy(view(obs)), 100)
            shares = np.bincount(caught, minlength=config.n_targets + 1) / len(caught)
            print(
                f"| {arena:.0f} m | {label} | {' / '.join(f'{s:.2f}' for s in shares)} | {shares[-1]:.2f} | "
                f"{critic_fit(model, config, view)} |",
                flush=True,
            )


if __name__ == "__main__":
    main()

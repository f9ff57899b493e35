"""Do GCMSA's UAVs that go after the same target agree on a goal more than UAVs that go after
different ones? The goal-agreement measurement of issue 33, for any GCMSA model on a two-target preset.

Plays ``--episodes`` validation episodes (episode k seeded 1,000,000 + k, ``sb3_roundup.protocol``)
of ``--env`` with each model given (through ``--view`` if it plays through one) and, at every step
where every target is known and none is caught yet (the part of an episode where the team has to
split), takes each UAV's local goal cognition q(g | o_i) (the actor's Gaussian, Eq. 20-22) and the
target it goes after, its nearest one. For every pair of UAVs of an arena it computes the symmetric
KL divergence between their cognitions, 0.5 (KL(q_i || q_k) + KL(q_k || q_i)), and averages it over
the pairs that go after the same target and over those that go after different ones.

Per model it prints both means, their ratio (different / same: above 1, teammates after the same
target agree more), and the mean over episodes of each episode's difference (different - same) with
a 95% bootstrap interval over episodes; episodes with no pair of one kind are left out of that.

    python benchmarks/goal_agreement.py zoo/models/gcmsa/roundup-6v2/model.zip --env roundup-6v2 --view as-4v1
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch as th

from sb3_roundup.env.config import SCENARIOS, make_config
from sb3_roundup.env.core import RoundupCore
from sb3_roundup.env.views import VIEWS
from sb3_roundup.policies.distributions import Gaussian, kl_divergence
from sb3_roundup.protocol import VALIDATION_SEED
from sb3_roundup.zoo.intervals import mean_interval
from sb3_roundup.zoo.models import load_for_scenario


def pairwise_symmetric_kl(cognition: Gaussian) -> th.Tensor:
    """``(B, N, N)``: the symmetric KL between the cognitions ``(B, N, L)`` of every two UAVs of an arena."""
    p = Gaussian(cognition.mean.unsqueeze(2), cognition.log_std.unsqueeze(2))  # UAV i on axis 1
    q = Gaussian(cognition.mean.unsqueeze(1), cognition.log_std.unsqueeze(1))  # UAV k on axis 2
    return 0.5 * (kl_divergence(p, q) + kl_divergence(q, p))


def pursued_targets(core: RoundupCore) -> np.ndarray:
    """``(B, N)``: the index of the target nearest to each UAV."""
    offsets = core.uav_pos[:, :, None, :] - core.target_pos[:, None, :, :]  # (B, N, M, 2)
    return np.linalg.norm(offsets, axis=-1).argmin(axis=-1)


def agreement(model_path: Path, env_id: str, view: str | None, episodes: int) -> dict[str, np.ndarray]:
    """Per episode: the summed symmetric KL and the pair counts of same-target and different-target
    pairs, and whether the episode succeeded (the model plays its deterministic actions, as ``evaluate``)."""
    config = make_config(env_id)
    model = load_for_scenario("gcmsa", model_path, env_id, view=view)
    shown = None if view is None else VIEWS[view].bind(config)
    core = RoundupCore(config, episodes)
    core.reset_arenas(range(episodes), seeds=[VALIDATION_SEED + k for k in range(episodes)])
    n = config.n_uavs
    upper = np.triu(np.ones((n, n), dtype=bool), k=1)  # each pair once
    totals = {key: np.zeros(episodes) for key in ("same_kl", "same_pairs", "different_kl", "different_pairs", "success")}
    running = np.ones(episodes, dtype=bool)
    while running.any():
        obs = core.observations()
        seen = obs if shown is None else shown(obs)
        flat = seen.reshape(-1, seen.shape[-1])  # one row per UAV, as evaluate plays (the same bits)
        actions, _ = model.predict(flat, deterministic=True)
        splitting = running & core.known.all(axis=1) & ~core.caught.any(axis=1)
        if splitting.any():
            with th.no_grad():
                cognition = model.actor(th.as_tensor(flat, dtype=th.float32)).cognition
            shaped = Gaussian(*(part.reshape(episodes, n, -1) for part in cognition))
            kl = pairwise_symmetric_kl(shaped).numpy()
            pursued = pursued_targets(core)
            same = pursued[:, :, None] == pursued[:, None, :]
            for kind, pairs in (("same", same & upper), ("different", ~same & upper)):
                pairs = pairs & splitting[:, None, None]
                totals[f"{kind}_kl"] += (kl * pairs).sum(axis=(1, 2))
                totals[f"{kind}_pairs"] += pairs.sum(axis=(1, 2))
        result = core.step(np.asarray(actions, dtype=np.float64).reshape(episodes, n))
        totals["success"] += running & result.terminated
        running &= ~(result.terminated | result.truncated)
    return totals


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("models", nargs="+", type=Path, help="GCMSA model files (.zip)")
    parser.add_argument("--env", default="roundup-6v2", choices=sorted(SCENARIOS))
    parser.add_argument("--view", default=None, choices=sorted(VIEWS), help="the view the models play through")
    parser.add_argument("--episodes", type=int, default=200)
    args = parser.parse_args()
    if make_config(args.env).n_targets < 2:
        parser.error(f"--env {args.env} has one target: every UAV goes after the same one")
    if args.episodes < 2:
        parser.error(f"--episodes {args.episodes} is invalid: must be >= 2")
    th.set_num_threads(1)
    view = f" through {args.view}" if args.view else ""
    print(
        f"{args.env}{view}, {args.episodes} validation episodes (episode k seeded {VALIDATION_SEED:,} + k); "
        "symmetric KL between the UAVs' goal cognitions while every target is known and none is caught"
    )
    print(
        "| model | success | same target: mean KL (pairs) | different targets: mean KL (pairs) | different / same "
        "| per-episode difference [95% CI] |"
    )
    print("|---|---:|---:|---:|---:|---:|")
    for path in args.models:
        t = agreement(path, args.env, args.view, args.episodes)
        same = t["same_kl"].sum() / max(t["same_pairs"].sum(), 1)
        different = t["different_kl"].sum() / max(t["different_pairs"].sum(), 1)
        both = (t["same_pairs"] > 0) & (t["different_pairs"] > 0)
        per_episode = t["different_kl"][both] / t["different_pairs"][both] - t["same_kl"][both] / t["same_pairs"][both]
        mean, low, high = mean_interval(per_episode) if both.sum() >= 2 else (float("nan"),) * 3
        ratio = different / same if same > 0 else float("nan")
        print(
            f"| {path} | {t['success'].mean():.2f} | {same:.3f} ({int(t['same_pairs'].sum()):,}) "
            f"| {different:.3f} ({int(t['different_pairs'].sum()):,}) | {ratio:.2f} "
            f"| {mean:.3f} [{low:.3f}, {high:.3f}] ({int(both.sum())} episodes) |"
        )


if __name__ == "__main__":
    main()

"""Stage-1 actors on a two-target preset, checkpoint by checkpoint, against their mean (``sb3_roundup.zoo.averaging``).

For each run folder (a roundup-4v1 GCMSA run with checkpoints), plays the preset's episodes
(seeded as training-time evaluations are; ``--heldout`` for the held-out ones) with the actor of
each checkpoint from ``--from-steps``' smallest value on, with the final model's actor target, and
with the actor averaged over the checkpoints from each ``--from-steps`` value on, all built with
the actor options of ``--actor-options`` (``gcmsa-zero-shot-search``'s by default), and prints the
success rates as a markdown table:

    python benchmarks/checkpoint_averaging.py results/gcmsa/roundup-4v1_7 results/gcmsa/roundup-4v1_6 \\
        --env roundup-6v2 --episodes 150 --from-steps 800000 1200000

``--means-only`` plays the averaged actors alone (for long samples of a few windows).

Used in docs/results.md ("One actor for the second half of stage 1").
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from zero_shot_transfer import catches, transferred

from sb3_roundup import GCMSA
from sb3_roundup.env.config import SCENARIOS, make_config
from sb3_roundup.evaluation import HELDOUT_SEED, model_policy
from sb3_roundup.zoo.averaging import average_actor, checkpoints_from
from sb3_roundup.zoo.callbacks import EVAL_SEED
from sb3_roundup.zoo.curriculum import AS_4V1_SEARCH_POLICY
from sb3_roundup.zoo.models import load_saved

#: ``gcmsa-zero-shot-search``'s actor options, as ``--actor-options`` takes them.
SEARCH_OPTIONS = {"nearest_target_only": True, "length_scale": 1.6, "nearest_teammates": 3, "pursuit_capacity": 4}
assert all(f"{key}={value}" in AS_4V1_SEARCH_POLICY for key, value in SEARCH_OPTIONS.items())


def success(source: Path, env_id: str, options: dict, episodes: int, seed: int, weights: str = "actor") -> float:
    """The success rate of ``source``'s actor (or, with ``weights="actor_target"``, its actor target)."""
    saved = load_saved(GCMSA, source, "model")
    kwargs = {
        k: saved.policy_kwargs[k] for k in ("embed_dim", "n_heads", "net_arch", "latent_dim") if k in saved.policy_kwargs
    }
    model = transferred(str(source), env_id, {}, kwargs | options)
    if weights == "actor_target":
        model.actor.load_state_dict(saved.actor_target.state_dict())
    config = make_config(env_id)
    caught, _, _ = catches(config, model_policy(model), episodes, seed)
    return float(np.mean(caught == config.n_targets))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("runs", nargs="+", type=Path, help="roundup-4v1 GCMSA run folders with checkpoints")
    parser.add_argument("--env", default="roundup-6v2", choices=sorted(SCENARIOS))
    parser.add_argument("--episodes", type=int, default=150)
    parser.add_argument("--from-steps", type=int, nargs="+", default=[800_000], help="average from each of these on")
    parser.add_argument("--actor-options", default=json.dumps(SEARCH_OPTIONS), metavar="JSON")
    parser.add_argument("--heldout", action="store_true", help="play the held-out episodes, not the training-time ones")
    parser.add_argument(
        "--means-only", action="store_true", help="play the averaged actors only (not each checkpoint, nor the final actor)"
    )
    args = parser.parse_args()
    options, seed = json.loads(args.actor_options), HELDOUT_SEED if args.heldout else EVAL_SEED
    start = min(args.from_steps)
    episodes = f"{args.episodes} {'held-out ' if args.heldout else ''}episodes (episode k seeded {seed:,} + k)"
    print(f"{args.env}, {episodes}, actor options {options}")
    averaged = [f"mean actor from {steps:,}" for steps in args.from_steps]
    singles = [] if args.means_only else [f"each checkpoint from {start:,} on", "final actor", "final actor target"]
    print(f"| run | {' | '.join(singles + averaged)} |")
    print("|---|" + ("---|---:|---:|" if singles else "") + "---:|" * len(averaged))
    for run in args.runs:
        cells = [] if args.means_only else single_actors(run, args.env, options, args.episodes, seed, start)
        for steps in args.from_steps:
            mean_actor = average_actor(run, "gcmsa", "roundup-4v1", steps)
            cells.append(f"{success(mean_actor, args.env, options, args.episodes, seed):.2f}")
        print(f"| {run} | {' | '.join(cells)} |", flush=True)


def single_actors(run: Path, env_id: str, options: dict, episodes: int, seed: int, start: int) -> list[str]:
    """The cells of each checkpoint's actor from ``start`` on, the final actor and its target."""
    each = [success(path, env_id, options, episodes, seed) for path in checkpoints_from(run, start).values()]
    final = run / "roundup-4v1.zip"
    return [
        " / ".join(f"{s:.2f}" for s in each),
        f"{success(final, env_id, options, episodes, seed):.2f}",
        f"{success(final, env_id, options, episodes, seed, 'actor_target'):.2f}",
    ]


if __name__ == "__main__":
    main()

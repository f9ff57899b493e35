"""A GCMSA actor trained on one preset, acting unchanged on another: how many targets it rounds up.

GCMSA's actor has no weight that depends on a preset's counts (``sb3_roundup/zoo/transfer.py``),
so a roundup-4v1 actor can act on roundup-6v2 or 8v2 as it is. This plays episodes with it
(seeded as training-time evaluations are) and prints, per setting, the share of episodes that
caught 0, 1, ... targets, the success rate, the mean step of the first catch and how soon the
team found its first and second target, with caught targets hidden from the observations (the
default) and shown (``observe_caught_targets=True``, as in sb3-roundup 0.1); ``--scripted`` adds
the scripted controller's row for each setting, for scale:

    python benchmarks/zero_shot_transfer.py results/curriculum/gcmsa/roundup-4v1_1/roundup-4v1.zip \
        --env roundup-6v2 roundup-8v2 --env-kwargs '{}' '{"arena_size": 2500.0}'

``--focus nearest team assigned`` adds, for each setting, rows where every UAV is shown one target
only and the others' tokens are zeroed as if unknown: its own nearest known target (``nearest``,
each UAV for itself), the known target nearest the team's centroid (``team``, one target for the
whole team), or the one the greedy nearest-pair assignment gives it (``assigned``, at most
ceil(N / targets) UAVs to each, the scripted controller's split). A diagnosis of what seeing one
target at a time is worth to an actor, and whether the team must agree on it, not a policy: the
last two rules read every UAV's position. ``--observe-as 2500`` adds, for each setting, rows where
the observations are put in the units of a 2500 m arena (every length over 2500 m instead of over
the arena's side, clipped to [-1, 1]): what the actor's mismatch of scale costs it in a larger arena.
``--actor-options`` adds, for each setting, rows played by the actor built with GCMSA's actor
options (``nearest_target_only``, ``length_scale``, ``nearest_teammates``) as ``compare``'s
curricula build it, one row per JSON dict. ``--heldout`` plays the held-out episodes of
``sb3-roundup evaluate`` and ``compare`` instead of
the training-time evaluations' (which pick a run's ``best_model.zip``).

Used in docs/results.md ("roundup-6v2").
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from sb3_roundup import GCMSA, make_vec_env
from sb3_roundup.env.assignment import assign_targets
from sb3_roundup.env.config import SCENARIOS, make_config
from sb3_roundup.env.core import RoundupCore
from sb3_roundup.env.observation import ObservationLayout
from sb3_roundup.env.scripted import ScriptedController
from sb3_roundup.evaluation import HELDOUT_SEED, model_policy
from sb3_roundup.policies.gcmsa import length_factors
from sb3_roundup.zoo.callbacks import EVAL_SEED
from sb3_roundup.zoo.models import load_saved
from sb3_roundup.zoo.transfer import transfer_actor

FOCUS_RULES = ("nearest", "team", "assigned")


def show_one_target(config, policy, rule: str):
    """``policy`` acting on observations in which each UAV sees one pursued target only (see ``--focus``)."""
    layout = ObservationLayout.build(config.n_uavs, config.n_targets, config.n_obstacles)
    known, caught = layout.field_index("targets", "known"), layout.field_index("targets", "caught")
    block = layout.targets

    def act(observations: np.ndarray) -> np.ndarray:
        obs = np.array(observations, dtype=np.float32)
        uav = (layout.own.take(obs)[..., 0, :2] + 1.0) / 2.0  # (B, N, 2), in arena sides
        tokens = block.take(obs)  # (B, N, M, width): a copy, written back below
        shared = tokens[:, 0]  # detection is shared: UAV 0's picture is everyone's
        target = uav[:, :1] + shared[..., :2]  # (B, M, 2)
        pursued = (shared[..., known] > 0.5) & (shared[..., caught] < 0.5)
        if rule == "nearest":
            gap = np.linalg.norm(target[:, None] - uav[:, :, None], axis=-1)  # (B, N, M)
            chosen = np.argmin(np.where(pursued[:, None], gap, np.inf), axis=2)
        elif rule == "team":
            gap = np.linalg.norm(target - uav.mean(axis=1, keepdims=True), axis=-1)
            chosen = np.argmin(np.where(pursued, gap, np.inf), axis=1)[:, None].repeat(config.n_uavs, axis=1)
        else:
            chosen = assign_targets(uav, target, pursued)
        hidden = pursued[:, None, :] & (chosen[..., None] != np.arange(config.n_targets))
        tokens[hidden] = 0.0
        obs[..., block.start : block.stop] = tokens.reshape(*obs.shape[:-1], -1)
        return policy(obs)

    return act


def observed_as(config, policy, side: float):
    """``policy`` acting on observations whose lengths are in units of a ``side``-metre arena (the
    observations divide positions, distances and radii by the arena's side), clipped to [-1, 1]:
    what ``GCMSAPolicy(length_scale=arena / side)`` does inside the actor."""
    layout = ObservationLayout.build(config.n_uavs, config.n_targets, config.n_obstacles)
    factors = length_factors(layout, config.arena_size / side).numpy()

    def act(observations: np.ndarray) -> np.ndarray:
        return policy(np.clip(np.asarray(observations, dtype=np.float32) * factors, -1.0, 1.0))

    return act


def catches(config, policy, episodes: int, seed: int = EVAL_SEED) -> tuple[np.ndarray, float, np.ndarray]:
    """Targets caught per episode ``(E,)``, the mean step of the first catch (NaN if none), and the
    step at which the team first knew its first, second, ... target ``(E, M)`` (NaN: never)."""
    core = RoundupCore(config, episodes)
    core.reset_arenas(range(episodes), seeds=[seed + k for k in range(episodes)])
    running = np.ones(episodes, dtype=bool)
    caught = np.zeros(episodes, dtype=int)
    first = np.full(episodes, np.nan)
    known_at = np.full((episodes, config.n_targets), np.nan)
    for step in range(1, config.max_steps + 1):
        result = core.step(np.asarray(policy(core.observations()), dtype=np.float64).reshape(episodes, config.n_uavs))
        now = core.caught.sum(axis=1)
        first = np.where(np.isnan(first) & (now > 0) & running, step, first)
        known_at = np.where(np.isnan(known_at) & core.known & running[:, None], step, known_at)
        ended = running & (result.terminated | result.truncated)
        caught = np.where(ended, now, caught)
        running &= ~ended
        if not running.any():
            break
    first_catch = float(np.nanmean(first)) if np.isfinite(first).any() else float("nan")
    return caught, first_catch, np.sort(known_at, axis=1)  # NaN sorts last: column j is the (j+1)-th target found


def found(known_at: np.ndarray) -> str:
    """``share found (median step)`` of the first, second, ... target found."""
    cells = []
    for column in known_at.T:
        seen = np.isfinite(column)
        cells.append(f"{seen.mean():.2f} ({np.median(column[seen]):.0f})" if seen.any() else "0.00")
    return " / ".join(cells)


def row(env_id: str, overrides: dict, label: str, config, policy, episodes: int, seed: int = EVAL_SEED) -> str:
    """One table row: ``policy`` playing ``episodes`` episodes of ``config`` (episode k seeded ``seed + k``)."""
    caught, first, known_at = catches(config, policy, episodes, seed)
    shares = np.bincount(caught, minlength=config.n_targets + 1) / episodes
    return (
        f"| {env_id} | {json.dumps(overrides)} | {label} | "
        f"{' / '.join(f'{s:.2f}' for s in shares)} | {shares[-1]:.2f} | {first:.0f} | {found(known_at)} |"
    )


def transferred(source: str, env_id: str, overrides: dict, policy_kwargs: dict) -> GCMSA:
    """A GCMSA model of ``env_id`` (with ``overrides``) acting with ``source``'s actor, built with ``policy_kwargs``."""
    # One model per setting: an override of a count (n_uavs, n_targets) changes the observation size.
    model = GCMSA("MlpPolicy", make_vec_env(env_id, 1, **overrides), device="cpu", policy_kwargs=policy_kwargs)
    transfer_actor(model, source)
    model.policy.set_training_mode(False)
    return model


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("source", help="a saved GCMSA model (.zip) whose actor is carried over")
    parser.add_argument("--env", nargs="+", default=["roundup-6v2"], choices=sorted(SCENARIOS))
    parser.add_argument("--env-kwargs", nargs="+", default=["{}"], help="RoundupConfig overrides as JSON, one setting each")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument(
        "--heldout", action="store_true", help="play the held-out episodes of evaluate and compare, not the training-time ones"
    )
    parser.add_argument("--scripted", action="store_true", help="add the scripted controller's row for each setting")
    parser.add_argument(
        "--observe-as", type=float, metavar="SIDE", help="add rows with the observations in a SIDE-metre arena's units"
    )
    parser.add_argument(
        "--focus", nargs="*", default=[], choices=FOCUS_RULES, help="add rows with one target shown to each UAV"
    )
    parser.add_argument(
        "--actor-options", nargs="*", default=[], metavar="JSON", help="add rows played with these GCMSA actor options"
    )
    args = parser.parse_args()
    seed = HELDOUT_SEED if args.heldout else EVAL_SEED
    source = load_saved(GCMSA, Path(args.source), "source")
    kwargs = {
        k: source.policy_kwargs[k]
        for k in ("embed_dim", "n_heads", "net_arch", "latent_dim", "nearest_target_only", "length_scale", "nearest_teammates")
        if k in source.policy_kwargs
    }
    episodes = f"{args.episodes} {'held-out ' if args.heldout else ''}episodes per row (episode k seeded {seed:,} + k)"
    print(f"actor of {args.source} ({source.num_timesteps:,} agent-steps), {episodes}")
    print(
        "| preset | overrides | caught targets | share of episodes catching 0 / 1 / ... | success | first catch (step) "
        "| 1st / 2nd / ... target found: share of episodes (median step) |"
    )
    print("|---|---|---|---|---:|---:|---|")
    for env_id in args.env:
        for overrides in map(json.loads, args.env_kwargs):
            model = transferred(args.source, env_id, overrides, kwargs)
            for observe in (False, True):
                config = make_config(env_id, **overrides, observe_caught_targets=observe)
                label = "shown" if observe else "hidden"
                print(row(env_id, overrides, label, config, model_policy(model), args.episodes, seed))
            config = make_config(env_id, **overrides)
            for rule in args.focus:
                policy = show_one_target(config, model_policy(model), rule)
                print(row(env_id, overrides, f"hidden, one target shown ({rule})", config, policy, args.episodes, seed))
            if args.observe_as:
                as_side = f"in {args.observe_as:.0f} m units"
                policy = observed_as(config, model_policy(model), args.observe_as)
                print(row(env_id, overrides, f"hidden, {as_side}", config, policy, args.episodes, seed))
                for rule in args.focus:
                    policy = show_one_target(config, observed_as(config, model_policy(model), args.observe_as), rule)
                    label = f"hidden, {as_side}, one target shown ({rule})"
                    print(row(env_id, overrides, label, config, policy, args.episodes, seed))
            for options in args.actor_options:
                optioned = model_policy(transferred(args.source, env_id, overrides, kwargs | json.loads(options)))
                print(row(env_id, overrides, f"hidden, actor options {options}", config, optioned, args.episodes, seed))
            if args.scripted:
                print(row(env_id, overrides, "scripted controller", config, ScriptedController(config), args.episodes, seed))


if __name__ == "__main__":
    main()

"""The ``sb3-roundup`` command line: ``list``, ``enjoy`` and ``evaluate`` (``train`` and friends come later).

Each sub-command is one function ``cmd_<name>(args)`` registered in :func:`build_parser`, so new
sub-commands plug in without touching the others.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path

from sb3_roundup.env.config import SCENARIOS, RoundupConfig, make_config
from sb3_roundup.evaluation import JointPolicy, random_policy, record_episode, run_episodes

#: Controllers that need no training, by name.
BUILTIN_CONTROLLERS = ("scripted", "random")


def _controller(name: str, config: RoundupConfig, seed: int) -> JointPolicy:
    if name == "scripted":
        from sb3_roundup.env.scripted import ScriptedController

        return ScriptedController(config)
    if name == "random":
        return random_policy(seed)
    raise SystemExit(f"error: unknown controller {name!r}; allowed: {list(BUILTIN_CONTROLLERS)}")


def _env_kwargs(args: argparse.Namespace) -> dict:
    """``--env-kwargs`` as a dict of RoundupConfig overrides (bad JSON is a ValueError, reported cleanly)."""
    overrides = json.loads(args.env_kwargs) if args.env_kwargs else {}
    if not isinstance(overrides, dict):
        raise ValueError(f"--env-kwargs must be a JSON object of RoundupConfig fields, got {args.env_kwargs!r}")
    return overrides


def _check_new_file(path: str | None, overwrite: bool) -> None:
    if path and Path(path).exists() and not overwrite:
        raise SystemExit(f"error: {path} already exists; pass --overwrite to replace it")


def cmd_list(args: argparse.Namespace) -> None:
    """Print every scenario and its parameters."""
    base = make_config().to_dict()
    for name in SCENARIOS:
        cfg = make_config(name).to_dict()
        counts = f"{cfg['n_uavs']} UAVs, {cfg['n_targets']} target(s), {cfg['n_obstacles']} obstacle(s)"
        print(f"{name}: {counts}, {cfg['arena_size'] / 1000:g} km x {cfg['arena_size'] / 1000:g} km, {cfg['max_steps']} steps")
        if args.verbose:
            for key, value in cfg.items():
                print(f"    {key} = {value}")
    if not args.verbose:
        shared = ", ".join(
            f"{k}={v:g}"
            for k, v in base.items()
            if k in ("detection_range", "perception_range", "capture_distance", "uav_speed", "target_speed", "dt")
        )
        print(f"shared: {shared} (metres, seconds); `sb3-roundup list -v` prints every field")


def cmd_enjoy(args: argparse.Namespace) -> None:
    """Run one episode of a controller, print its result, optionally write a GIF and a PNG."""
    _check_new_file(args.gif, args.overwrite)
    _check_new_file(args.png, args.overwrite)
    config = make_config(args.env, **_env_kwargs(args))
    episode = record_episode(config, _controller(args.algo, config, args.seed), seed=args.seed)
    outcome = "success" if episode.success else "failure"
    print(f"{args.algo} on {args.env} (seed {args.seed}): {outcome} after {episode.length} steps, ", end="")
    print(f"team episode reward {episode.team_reward:.2f}")
    from sb3_roundup.env.render import save_animation, save_trajectory_plot

    if args.png:
        print(f"wrote {save_trajectory_plot(args.png, episode.config, episode.obstacle_pos, episode.trail)}")
    if args.gif:
        print(f"rendering {episode.length + 1} frames ...", file=sys.stderr)
        print(f"wrote {save_animation(args.gif, episode.config, episode.obstacle_pos, episode.trail, every=args.every)}")


def cmd_evaluate(args: argparse.Namespace) -> None:
    """Success rate and team reward of a controller over many seeded episodes."""
    if args.n_episodes < 1:
        raise ValueError(f"--n-episodes={args.n_episodes} is invalid: must be >= 1")
    for scenario in args.env:
        config = make_config(scenario, **_env_kwargs(args))
        stats = run_episodes(config, _controller(args.algo, config, args.seed), args.n_episodes, seed=args.seed)
        s = stats.summary()
        lo, hi = s["success_ci95"]
        print(
            f"{args.algo} {scenario}: success {s['success_rate']:.2f} (95% CI {lo:.2f}-{hi:.2f}) "
            f"over {s['episodes']} episodes, team reward {s['mean_team_reward']:.1f} +- {s['std_team_reward']:.1f}, "
            f"length {s['mean_length']:.0f}"
        )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="sb3-roundup", description="UAV swarm roundup with Stable-Baselines3.")
    sub = parser.add_subparsers(dest="command", required=True)
    commands: dict[str, Callable[[argparse.Namespace], None]] = {}

    p = sub.add_parser("list", help="list the scenarios and their parameters")
    p.add_argument("-v", "--verbose", action="store_true", help="print every configuration field")
    commands["list"] = cmd_list

    p = sub.add_parser("enjoy", help="run one episode and render it")
    p.add_argument("algo", choices=BUILTIN_CONTROLLERS, help="controller to run")
    p.add_argument("--env", default="roundup-3v1", choices=sorted(SCENARIOS), help="scenario")
    p.add_argument("--seed", type=int, default=0, help="episode seed")
    p.add_argument("--gif", help="write the episode as an animated GIF here")
    p.add_argument("--png", help="write the trajectory plot (Fig. 8-10 style) here")
    p.add_argument("--every", type=int, default=2, help="GIF frame every N steps (default 2)")
    p.add_argument("--env-kwargs", help="RoundupConfig overrides as JSON, e.g. '{\"max_steps\": 100}'")
    p.add_argument("--overwrite", action="store_true", help="replace existing output files")
    commands["enjoy"] = cmd_enjoy

    p = sub.add_parser("evaluate", help="success rate over many episodes")
    p.add_argument("algo", choices=BUILTIN_CONTROLLERS, help="controller to evaluate")
    p.add_argument("--env", nargs="+", default=["roundup-3v1"], choices=sorted(SCENARIOS), help="scenario(s)")
    p.add_argument("-n", "--n-episodes", type=int, default=100, help="episodes per scenario (default 100)")
    p.add_argument("--seed", type=int, default=0, help="episode k is seeded with seed + k")
    p.add_argument("--env-kwargs", help="RoundupConfig overrides as JSON")
    commands["evaluate"] = cmd_evaluate

    parser.set_defaults(_commands=commands)
    return parser


def main(argv: list[str] | None = None) -> None:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        args._commands[args.command](args)
    except ValueError as err:  # bad configuration values: a message, not a traceback
        parser.exit(2, f"error: {err}\n")


if __name__ == "__main__":
    main()

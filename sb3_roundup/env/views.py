"""Observation views: a preset's observations shown as those of a smaller layout.

A :class:`ReductionView` turns each UAV's observation of an N-UAV, M-target arena into the
observation of a smaller one: the nearest ``n_targets`` known targets, the nearest
``n_uavs - 1`` teammates, every obstacle, and optionally every length in the units of another
arena side. Any policy trained on the smaller preset can then play the larger one through it
(GCMSA, MADDPG, SB3's TD3 or SAC: the view sits in front of the policy, not inside it). It is a
hand-written part of the controller, not of what was learnt, and result tables name it.

What it decides, for each UAV and step, from that UAV's own observation only:

* ``pursuit_capacity`` (optional): while some target is still to be found (neither known nor
  caught), a known target is hidden from a UAV that has that many teammates or more nearer to it
  than itself, so that the rest of the team searches.
* ``n_targets``: of the known targets left, the nearest (the lower index first on a tie), in
  index order; a slot with no target left shows an unknown target (zeros), as a one-target
  preset does before its target is found.
* ``n_uavs``: the ``n_uavs - 1`` nearest teammates (the lower index first on a tie), in index
  order, as the environment lists teammates.
* ``arena_size``: lengths (wall distances, dx, dy, distances, radii; all over the arena's side)
  times ``source side / arena_size``, clipped to [-1, 1], so that an arena of another size reads
  at the sizes the policy learnt. The UAV's own position stays a position in the arena.

:data:`VIEWS` names the views the zoo's recipes use. ``sb3-roundup evaluate --view NAME`` plays a
model through one, and a hyperparameter block's ``view:`` key trains through one.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvObs, VecEnvStepReturn

from sb3_roundup.env.config import RoundupConfig
from sb3_roundup.env.observation import ObservationLayout
from sb3_roundup.env.spaces import observation_space

#: The observation's fields that are lengths over the arena's side (the own x, y are positions in it).
LENGTH_FIELDS = frozenset({"west", "east", "south", "north", "dx", "dy", "distance", "surface_distance", "radius"})


@dataclass(frozen=True)
class ReductionView:
    """Show an N-UAV, M-target preset as an ``n_uavs``-UAV, ``n_targets``-target one (module docstring).

    :param n_uavs: UAVs of the layout shown (the UAV itself and its ``n_uavs - 1`` nearest teammates).
    :param n_targets: targets of the layout shown (the nearest known ones).
    :param arena_size: the arena side whose units the lengths are shown in, m (``None``: the source's).
    :param pursuit_capacity: hide a known target from a UAV with this many teammates nearer to it while
        another target is still to be found (``None``: never).
    """

    n_uavs: int
    n_targets: int
    arena_size: float | None = None
    pursuit_capacity: int | None = None

    def __post_init__(self) -> None:
        for name, least in (("n_uavs", 2), ("n_targets", 1), ("pursuit_capacity", 1)):
            value = getattr(self, name)
            if value is None and name == "pursuit_capacity":
                continue
            if isinstance(value, bool) or not isinstance(value, int) or value < least:
                raise ValueError(f"view {name}={value!r} is invalid: must be an integer >= {least}")
        size = self.arena_size
        if size is not None and (isinstance(size, bool) or not isinstance(size, (int, float)) or not size > 0):
            raise ValueError(f"view arena_size={size!r} is invalid: must be a number > 0 (metres) or None")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def bind(self, config: RoundupConfig) -> BoundView:
        """This view on ``config``'s observations; refuses a preset smaller than the layout shown."""
        if config.n_uavs < self.n_uavs or config.n_targets < self.n_targets:
            raise ValueError(
                f"view {self.describe()} cannot show a preset of {config.n_uavs} UAVs and {config.n_targets} target(s): "
                "it only removes UAVs and targets"
            )
        return BoundView(self, config)

    def describe(self) -> str:
        """A short name for tables: ``"4 UAVs, 1 target, 2500 m units, 4 per target while searching"``."""
        parts = [f"{self.n_uavs} UAVs", f"{self.n_targets} target{'s' * (self.n_targets > 1)}"]
        if self.arena_size is not None:
            parts.append(f"{self.arena_size:g} m units")
        if self.pursuit_capacity is not None:
            parts.append(f"{self.pursuit_capacity} per target while searching")
        return ", ".join(parts)


class BoundView:
    """A :class:`ReductionView` on one source layout: ``view(obs)`` maps ``(..., source.size)`` to
    ``(..., layout.size)``."""

    def __init__(self, view: ReductionView, config: RoundupConfig) -> None:
        self.view = view
        self.source = ObservationLayout.of(config)
        self.layout = ObservationLayout.build(view.n_uavs, view.n_targets, config.n_obstacles, config.observe_search)
        factor = 1.0 if view.arena_size is None else config.arena_size / view.arena_size
        self.scale = None if factor == 1.0 else _length_factors(self.layout, factor)
        targets = self.source.targets
        self.known, self.caught = (targets.fields.index(name) for name in ("known", "caught"))
        self.distance = targets.fields.index("distance")
        # A capacity at or above the teammates' count never binds; one target leaves nothing to find.
        capacity = view.pursuit_capacity
        binds = capacity is not None and targets.count > 1 and capacity <= self.source.teammates.count
        self.capacity = capacity if binds else None

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32)
        if obs.shape[-1] != self.source.size:
            raise ValueError(f"observations of {obs.shape[-1]} values; this view reads {self.source.size}")
        src, out_layout = self.source, self.layout
        targets, mates = src.targets.take(obs), src.teammates.take(obs)
        visible = targets[..., self.known] > 0.5  # (..., M)
        if self.capacity is not None:
            visible &= self._pursued(targets, mates)
        shown_targets = _nearest(targets, visible, targets[..., self.distance], self.view.n_targets)
        all_mates = np.ones(mates.shape[:-1], dtype=bool)
        shown_mates = _nearest(mates, all_mates, mates[..., self.distance], self.view.n_uavs - 1)
        out = np.empty((*obs.shape[:-1], out_layout.size), dtype=np.float32)
        out[..., : src.targets.start] = obs[..., : src.targets.start]  # own and walls
        out[..., out_layout.targets.start : out_layout.targets.stop] = shown_targets.reshape(*obs.shape[:-1], -1)
        out[..., out_layout.teammates.start : out_layout.teammates.stop] = shown_mates.reshape(*obs.shape[:-1], -1)
        out[..., out_layout.obstacles.start :] = obs[..., src.obstacles.start :]
        if self.scale is not None:
            out = np.clip(out * self.scale, -1.0, 1.0)
        return out

    def _pursued(self, targets: np.ndarray, mates: np.ndarray) -> np.ndarray:
        """``(..., M)``: whether this UAV keeps each target, under the pursuit capacity."""
        target_xy, mate_xy = targets[..., :2], mates[..., :2]  # dx, dy from this UAV
        mate_gap = np.square(target_xy[..., None, :, :] - mate_xy[..., :, None, :]).sum(axis=-1)  # (..., N-1, M)
        own_gap = np.square(target_xy).sum(axis=-1)  # (..., M)
        nearer = (mate_gap < own_gap[..., None, :]).sum(axis=-2)
        unfound = (targets[..., self.known] < 0.5) & (targets[..., self.caught] < 0.5)
        searching = unfound.any(axis=-1, keepdims=True)
        return (nearer < self.capacity) | ~searching


def _nearest(tokens: np.ndarray, eligible: np.ndarray, distance: np.ndarray, k: int) -> np.ndarray:
    """``(..., k, width)``: the ``k`` nearest eligible tokens (lower index first on a tie) in index
    order, then zero tokens for the slots left."""
    count = tokens.shape[-2]
    ranked = np.where(eligible, distance, np.inf)
    order = np.argsort(ranked, axis=-1, kind="stable")[..., :k]  # the k nearest, nearest first
    kept = np.take_along_axis(eligible, order, axis=-1)
    order = np.where(kept, order, count)  # a slot with nothing eligible points past the end
    order.sort(axis=-1)  # index order; the empty slots last
    padded = np.concatenate([tokens, np.zeros_like(tokens[..., :1, :])], axis=-2)
    return np.take_along_axis(padded, order[..., None], axis=-2)


def _length_factors(layout: ObservationLayout, factor: float) -> np.ndarray:
    scale = np.ones(layout.size, dtype=np.float32)
    for block in layout.blocks:
        if block.name == "own":
            continue
        for column, name in enumerate(block.fields):
            if name in LENGTH_FIELDS:
                scale[block.start + column : block.stop : block.width] = factor
    return scale


#: The views the zoo's recipes name. ``as-4v1`` shows the two-target presets (4 km arenas) as
#: roundup-4v1: the nearest target, the three nearest teammates, 2.5 km units, and four UAVs at
#: most after a known target while the other is still to be found.
VIEWS: dict[str, ReductionView] = {
    "as-4v1": ReductionView(n_uavs=4, n_targets=1, arena_size=2500.0, pursuit_capacity=4),
}


def parse_view(spec: str | dict[str, Any] | ReductionView | None) -> ReductionView | None:
    """A view from its name in :data:`VIEWS`, a mapping of :class:`ReductionView`'s fields (or the
    same as JSON text), or ``None`` for no view; anything else is a ``ValueError`` naming it."""
    if spec is None or isinstance(spec, ReductionView):
        return spec
    if isinstance(spec, str):
        if spec in VIEWS:
            return VIEWS[spec]
        if not spec.lstrip().startswith("{"):
            raise ValueError(f"unknown view {spec!r}; allowed: {sorted(VIEWS)} or a mapping of {_field_names()}")
        try:
            spec = json.loads(spec)
        except json.JSONDecodeError as err:
            raise ValueError(f"view {spec!r} is not valid JSON: {err}") from None
    if not isinstance(spec, dict):
        raise ValueError(f"view {spec!r} is invalid: a name {sorted(VIEWS)} or a mapping of {_field_names()}")
    unknown = sorted(set(spec) - set(_field_names()))
    if unknown:
        raise ValueError(f"view field(s) {unknown} are unknown; allowed: {_field_names()}")
    return ReductionView(**spec)


def view_name(view: ReductionView | None) -> str | dict[str, Any] | None:
    """How a view is written in a run's files: its name in :data:`VIEWS`, or its fields."""
    if view is None:
        return None
    return next((name for name, known in VIEWS.items() if known == view), view.to_dict())


def _field_names() -> list[str]:
    return [f.name for f in fields(ReductionView)]


class ViewedVecEnv(VecEnvWrapper):
    """A roundup VecEnv whose observations (``terminal_observation`` included) pass through a view.

    It keeps the arenas and agents (``n_agents``) and shows the view's ``layout``, so GCMSA and
    MADDPG see a smaller layout and SB3's algorithms a smaller observation space.
    """

    def __init__(self, venv: VecEnv, view: ReductionView) -> None:
        config = venv.get_attr("config", [0])[0]
        self.bound = view.bind(config)
        self.n_agents = venv.get_attr("n_agents", [0])[0]
        self.layout = self.bound.layout
        super().__init__(venv, observation_space=observation_space(self.layout))

    def reset(self) -> VecEnvObs:
        return self.bound(self.venv.reset())

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        for info in infos:
            if "terminal_observation" in info:
                info["terminal_observation"] = self.bound(info["terminal_observation"])
        return self.bound(obs), rewards, dones, infos

"""Every quantity of the roundup task in one validated dataclass, plus the scenario presets.

Units: lengths in metres, speeds in metres per second, angles in radians, time in seconds.
The defaults are the calibrated scale of ``docs/environment.md``: Table 1 of the paper
keeps its counts, speeds and ratios, while the ranges and body sizes are rescaled so that
the task is discoverable in 200 steps (Table 1 as printed is not self-consistent).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

#: Where the distance term r_d is 0 (``RoundupConfig.distance_band``).
DISTANCE_BANDS = ("capture", "detection")


@dataclass(frozen=True)
class RoundupConfig:
    """Configuration of one roundup arena (Section 4 and Table 1 of Wei & Wei, Drones 2024).

    :param arena_size: side of the square arena, m (Table 1: 2.5 km).
    :param n_uavs: number of pursuing UAVs (Table 3: 3, 4, 6 or 8).
    :param n_targets: number of escaping targets.
    :param n_obstacles: number of fixed circular obstacles.
    :param uav_radius: body radius of a UAV, m; two UAVs closer than twice this collide.
    :param target_radius: body radius of a target, m.
    :param obstacle_radius: radius of an obstacle, m.
    :param detection_range: a UAV detects a target within this distance, m (D_a / D_d of the paper).
    :param perception_range: a target perceives (and escapes from) UAVs within this distance, m (D_t).
    :param capture_distance: a UAV counts as an encircler within this distance of the target, m.
        The paper declares success when the encirclers are closer than the target's perception range.
    :param interception_radius: rho of the success test, m: a UAV at distance d blocks the escape
        sector of half-width arcsin(min(1, rho / d)). ``None`` means capture_distance * sin(60 deg), so
        that three UAVs evenly spaced at the capture distance just close the circle.
    :param min_encirclers: fewest UAVs within the capture distance for a success.
    :param uav_speed: constant UAV speed, m/s (Eq. 12, Table 1: 5 m/s).
    :param target_speed: target speed while escaping, m/s (Table 1: 5.5 m/s).
    :param target_wander_speed: target speed while it perceives no UAV, m/s.
    :param target_wander_turn: largest random heading change of a wandering target per step, rad.
    :param target_max_turn: largest heading change of a target per step, rad.
    :param max_turn_rate: largest UAV heading rate, rad/s (theta_dot_max of Eq. 13).
    :param dt: simulation time step, s (Delta t of Eq. 13).
    :param max_steps: episode length in steps; the episode is truncated after it (Table 2: 200).
    :param boundary_margin: d_a of Eq. 17, m: the boundary penalty grows inside this distance of a wall.
        Targets also steer away from walls inside it.
    :param obstacle_margin: distance to an obstacle's surface inside which the obstacle penalty (Eq. 16)
        grows, m. Targets also steer away from obstacles inside it.
    :param reward_distance: alpha of Eq. 19, the weight of the distance band r_d (Eq. 14).
    :param distance_band: where r_d is 0: ``"capture"`` (within the capture distance, pulling each
        UAV in to it) or ``"detection"`` (anywhere within the detection range, as the paper's band
        is but for its negligible -1/d; the pull is only from beyond it), so that a UAV is not paid
        for closing in alone, which sets the target fleeing.
    :param reward_angle: beta of Eq. 19, the weight of the encirclement angle term r_ang (Eq. 15).
    :param reward_obstacle: gamma of Eq. 19, the weight of the obstacle penalty r_ob (Eq. 16).
    :param reward_boundary: delta of Eq. 19, the weight of the boundary penalty r_bou (Eq. 17).
    :param reward_collision: penalty per step for touching an obstacle or another UAV.
    :param reward_success: team reward for each target rounded up (the flag * 10 of Eq. 18-19).
    :param reward_discovery: team reward for each target first detected (not in the paper; 0 keeps
        its reward). The paper's terms pay nothing for finding a second target while the first is
        pursued; this pays the search itself.
    :param reward_coverage: team reward for searching the whole arena while some target is still
        to be found (not in the paper; 0 keeps its reward). The arena is cut into square cells of
        side ``search_cell``; a cell is searched once its centre has been within the detection range
        of some UAV, and each step pays ``reward_coverage`` times the share of the cells first
        searched on it, as long as a target is still unknown. The paper's distance term pulls
        towards a target the UAVs cannot see yet; this pays for ground they can choose to cover.
    :param search_cell: side of the cells of ``reward_coverage`` and ``observe_search``, m.
    :param observe_search: add the team's searched ground to every UAV's observation (not in the
        paper; off keeps its observation): per UAV, the unsearched share of the cells in each of 8
        sectors around it, the offset to the nearest unsearched cell and the unsearched share of the
        arena (``observation.py``). Detection is shared, and so is this record.
    """

    arena_size: float = 2500.0
    n_uavs: int = 3
    n_targets: int = 1
    n_obstacles: int = 1
    uav_radius: float = 30.0
    target_radius: float = 30.0
    obstacle_radius: float = 150.0
    detection_range: float = 500.0
    perception_range: float = 250.0
    capture_distance: float = 250.0
    interception_radius: float | None = None
    min_encirclers: int = 3
    uav_speed: float = 5.0
    target_speed: float = 5.5
    target_wander_speed: float = 2.5
    target_wander_turn: float = 0.3
    target_max_turn: float = 1.0
    max_turn_rate: float = 0.06
    dt: float = 10.0
    max_steps: int = 200
    boundary_margin: float = 100.0
    obstacle_margin: float = 100.0
    reward_distance: float = 0.5
    distance_band: str = "capture"
    reward_angle: float = 0.5
    reward_obstacle: float = 0.5
    reward_boundary: float = 0.5
    reward_collision: float = 0.5
    reward_success: float = 10.0
    reward_discovery: float = 0.0
    reward_coverage: float = 0.0
    search_cell: float = 250.0
    observe_search: bool = False

    def __post_init__(self) -> None:
        if self.interception_radius is None:
            object.__setattr__(self, "interception_radius", self.capture_distance * math.sin(math.pi / 3))
        self._validate()

    @property
    def rho(self) -> float:
        """The interception radius, resolved (never ``None``)."""
        assert self.interception_radius is not None
        return self.interception_radius

    def _validate(self) -> None:
        def fail(name: str, allowed: str) -> None:
            raise ValueError(f"RoundupConfig.{name}={getattr(self, name)!r} is invalid: {allowed}")

        for name in ("n_uavs", "n_targets", "min_encirclers", "max_steps"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                fail(name, "must be an integer >= 1")
        if not isinstance(self.n_obstacles, int) or isinstance(self.n_obstacles, bool) or self.n_obstacles < 0:
            fail("n_obstacles", "must be an integer >= 0")
        positive = (
            "arena_size",
            "uav_radius",
            "target_radius",
            "obstacle_radius",
            "detection_range",
            "perception_range",
            "capture_distance",
            "interception_radius",
            "uav_speed",
            "target_speed",
            "max_turn_rate",
            "dt",
            "boundary_margin",
            "obstacle_margin",
            "search_cell",
        )
        for name in positive:
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                fail(name, "must be a finite number > 0")
        non_negative = (
            "target_wander_speed",
            "target_wander_turn",
            "target_max_turn",
            "reward_distance",
            "reward_angle",
            "reward_obstacle",
            "reward_boundary",
            "reward_collision",
            "reward_success",
            "reward_discovery",
            "reward_coverage",
        )
        if not isinstance(self.observe_search, bool):
            fail("observe_search", "must be true or false")
        if self.distance_band not in DISTANCE_BANDS:
            fail("distance_band", f"must be one of {list(DISTANCE_BANDS)}")
        for name in non_negative:
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                fail(name, "must be a finite number >= 0")
        if self.n_uavs < self.min_encirclers:
            fail("n_uavs", f"must be >= min_encirclers={self.min_encirclers}")
        if self.perception_range >= self.detection_range:
            fail("perception_range", f"must be < detection_range={self.detection_range} (UAVs must see first)")
        if self.capture_distance > self.detection_range:
            fail("capture_distance", f"must be <= detection_range={self.detection_range}")
        if self.rho > self.capture_distance:
            fail("interception_radius", f"must be <= capture_distance={self.capture_distance}")
        if self.capture_distance <= self.uav_radius + self.target_radius:
            fail("capture_distance", f"must exceed uav_radius + target_radius={self.uav_radius + self.target_radius}")
        if self.target_wander_speed > self.target_speed:
            fail("target_wander_speed", f"must be <= target_speed={self.target_speed}")
        if self.uav_speed * self.dt >= self.capture_distance:
            fail("uav_speed", f"times dt={self.dt} must be < capture_distance={self.capture_distance} (one step)")
        if 2 * (self.obstacle_radius + self.detection_range) >= self.arena_size:
            fail(
                "arena_size",
                f"must exceed 2 * (obstacle_radius + detection_range)={2 * (self.obstacle_radius + self.detection_range)}",
            )

    @property
    def max_turn_per_step(self) -> float:
        """Largest UAV heading change in one step, rad."""
        return self.max_turn_rate * self.dt

    def replace(self, **overrides: Any) -> RoundupConfig:
        """Return a copy with some fields changed; unknown names raise ``ValueError``."""
        _check_keys(overrides)
        if "capture_distance" in overrides and "interception_radius" not in overrides:
            overrides["interception_radius"] = None
        return dataclasses.replace(self, **overrides)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


#: The fields that change what a UAV observes rather than the task: a recipe whose last stage sets them
#: is scored on its preset with them (the model reads nothing else), its reward and arena the preset's.
OBSERVATION_FIELDS = ("observe_search", "search_cell")


def observation_overrides(env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The :data:`OBSERVATION_FIELDS` among ``env_kwargs``."""
    return {name: value for name, value in env_kwargs.items() if name in OBSERVATION_FIELDS}


def _check_keys(overrides: dict[str, Any]) -> None:
    allowed = {f.name for f in dataclasses.fields(RoundupConfig)}
    unknown = sorted(set(overrides) - allowed)
    if unknown:
        raise ValueError(f"unknown RoundupConfig field(s) {unknown}; allowed: {sorted(allowed)}")


#: Table 3 of the paper: UAVs, targets and map size of each scenario; one obstacle each, 200 steps.
SCENARIOS: dict[str, dict[str, Any]] = {
    "roundup-3v1": dict(n_uavs=3, n_targets=1, arena_size=2500.0),
    "roundup-4v1": dict(n_uavs=4, n_targets=1, arena_size=2500.0),
    "roundup-6v2": dict(n_uavs=6, n_targets=2, arena_size=4000.0),
    "roundup-8v2": dict(n_uavs=8, n_targets=2, arena_size=4000.0),
}


def make_config(scenario: str | RoundupConfig = "roundup-3v1", **overrides: Any) -> RoundupConfig:
    """Build the config of a preset (or copy a given config), overriding any field by keyword.

    >>> make_config("roundup-4v1", max_steps=100).n_uavs
    4
    """
    if isinstance(scenario, RoundupConfig):
        return scenario.replace(**overrides) if overrides else scenario
    if scenario not in SCENARIOS:
        raise ValueError(f"unknown scenario {scenario!r}; allowed: {sorted(SCENARIOS)}")
    _check_keys(overrides)
    return RoundupConfig(**{**SCENARIOS[scenario], **overrides})


#: Overrides that make roundup-3v1 easy, for quick learning checks: an almost static target in a
#: small open arena, a wide capture ring, 50-step episodes. Random play still scores 0 there. The
#: reward weights are pinned: with a static target the spreading term matters less, and at the
#: default weight (0.5) it slows early learning.
EASY_SETTING: dict[str, Any] = dict(
    reward_distance=0.5,
    reward_angle=0.05,
    arena_size=1500.0,
    n_obstacles=0,
    target_speed=0.5,
    target_wander_speed=0.0,
    capture_distance=400.0,
    perception_range=300.0,
    detection_range=590.0,
    max_steps=50,
)

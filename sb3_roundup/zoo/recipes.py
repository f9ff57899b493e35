"""The recipe registry: every experiment ``compare``, ``train`` and tuning run, read from data files.

A recipe is ``zoo/recipes/<name>.yml`` (the name is the file's), for example::

    description: "gcmsa, 4v1 actor + view as-4v1"   # how tables name its rows
    kind: trained                                   # or: controller (scripted, random)
    algo: gcmsa                                     # an algorithm of sb3_roundup.zoo.algos.ALGOS
    presets: [roundup-6v2, roundup-8v2]             # the presets it is for (default: any)
    hyperparams: {alpha: 0.0}                       # laid over the algorithm's block, every stage
    stages:                                         # default: one stage, the whole budget on the preset
      - env: roundup-4v1                            # default: the preset
        share: 1.0                                  # of the preset's budget in episodes (last: the rest)
        env_kwargs: {arena_size: 2500.0}            # RoundupConfig overrides of this stage
        hyperparams: {critic_warmup: 3000}          # this stage's own, over the recipe's
        start: actor                                # stages 2+: from the previous stage's actor
                                                    # (--init-actor) or whole model (model: --trained-agent)
    average_from: 0.0                               # stage 1's actor averaged over its checkpoints from
                                                    # this share of its budget on (0: its final actor)
    view: as-4v1                                    # the final model plays the preset through this view

The stages together keep the preset's budget in episodes (the paper's 2000 episodes of 200 steps),
so a curriculum is compared with a plain run on as many episodes; a recipe is always scored on the
preset itself. A ``start: model`` stage continues the previous stage's newest checkpoint with its
replay buffer and its saved hyperparameters (only the stage's own are laid over them).
``policy_kwargs`` is a YAML mapping here, never a string. Every plain algorithm is a recipe too
(its name, one stage on the preset). Each file is checked on load; a bad one is a one-line
``ValueError`` naming the file, the key and what is allowed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sb3_roundup.env.config import SCENARIOS, make_config
from sb3_roundup.env.views import ReductionView, parse_view
from sb3_roundup.zoo.algos import ALGOS, check_arguments
from sb3_roundup.zoo.hyperparams import ZOO_KEYS, build_experiment
from sb3_roundup.zoo.paths import zoo_data
from sb3_roundup.zoo.yaml_io import read_mapping

KINDS = ("trained", "controller")
#: The controllers a ``kind: controller`` recipe names (its file's name).
CONTROLLERS = ("scripted", "random")
#: How a stage after the first starts from the one before it.
STARTS = ("actor", "model")
TOP_KEYS = ("description", "kind", "algo", "presets", "hyperparams", "stages", "average_from", "view")
STAGE_KEYS = ("env", "share", "env_kwargs", "hyperparams", "start")


@dataclass(frozen=True)
class Stage:
    """One training run of a recipe: ``env`` ``None`` is the preset the recipe is run on; ``share``
    ``None`` is the budget's rest; ``start`` ``None`` for stage 1, else one of :data:`STARTS`."""

    env: str | None = None
    share: float | None = None
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    hyperparams: dict[str, Any] = field(default_factory=dict)
    start: str | None = None


@dataclass(frozen=True)
class Recipe:
    """A recipe, as read from its file (module docstring)."""

    name: str
    description: str
    kind: str = "trained"
    algo: str | None = None
    presets: tuple[str, ...] | None = None
    hyperparams: dict[str, Any] = field(default_factory=dict)
    stages: tuple[Stage, ...] = (Stage(),)
    average_from: float = 0.0
    view: ReductionView | None = None
    source: Path | None = None

    @property
    def trained(self) -> bool:
        return self.kind == "trained"

    def check_preset(self, preset: str) -> None:
        """Refuse a preset the recipe is not for (its ``presets``), naming those it is for."""
        if self.presets is not None and preset not in self.presets:
            raise ValueError(f"recipe {self.name!r} is for {list(self.presets)}, not {preset!r}")

    def stage_env(self, index: int, preset: str) -> str:
        return self.stages[index].env or preset

    def stage_hyperparams(self, index: int) -> dict[str, Any]:
        """Stage ``index``'s ``-params``: the recipe's with the stage's own over them (a ``start: model``
        stage: its own only, the continued model keeps what it was saved with)."""
        stage = self.stages[index]
        shared = {} if stage.start == "model" else self.hyperparams
        return {**shared, **stage.hyperparams}

    def budgets(self, preset: str, n_timesteps: int | None = None) -> tuple[int, ...]:
        """Agent-steps of each stage for a budget of ``n_timesteps`` agent-steps on ``preset`` (default:
        the algorithm's hyperparameter file's), split by episodes."""
        if not self.trained:
            raise ValueError(f"recipe {self.name!r} is a controller: it trains nothing")
        budget = int(n_timesteps or build_experiment(self.algo, preset).n_timesteps)
        config = make_config(preset)
        episodes = budget / (config.max_steps * config.n_uavs)
        steps, played = [], 0
        for index, stage in enumerate(self.stages):
            cfg = make_config(self.stage_env(index, preset), **stage.env_kwargs)
            size = cfg.max_steps * cfg.n_uavs
            if index < len(self.stages) - 1:
                count = round(stage.share * episodes)
                played += count
                steps.append(count * size)
            else:
                steps.append(round((episodes - played) * size))
        return tuple(steps)

    def average_steps(self, budgets: tuple[int, ...]) -> int | None:
        """The agent-step from which stage 1's actor is averaged (``None``: its final actor)."""
        return round(budgets[0] * self.average_from) if self.average_from > 0 else None


def plain_recipe(algo: str) -> Recipe:
    """The implicit recipe of a plain algorithm: one stage on the preset with its hyperparameter file's block."""
    return Recipe(name=algo, description=f"{algo}, trained on the preset", kind="trained", algo=algo)


def recipes_folder() -> Path:
    return zoo_data() / "recipes"


def load_recipe(path: str | Path) -> Recipe:
    """Read and check ``<name>.yml``; every mistake is a ``ValueError`` naming the file and the key."""
    path = Path(path)
    data = read_mapping(path, str(path), f"of {list(TOP_KEYS)}")

    def bad(key: str, value: Any, allowed: str) -> ValueError:
        return ValueError(f"{path}: {key}={value!r} is invalid; allowed: {allowed}")

    unknown = sorted(set(data) - set(TOP_KEYS))
    if unknown:
        raise ValueError(f"{path}: unknown key(s) {unknown}; allowed: {list(TOP_KEYS)}")
    name = path.stem
    description = data.get("description")
    if not isinstance(description, str) or not description.strip() or "\n" in description.strip():
        raise bad("description", description, "one line of text (how tables name the recipe's rows)")
    kind = data.get("kind", "trained")
    if kind not in KINDS:
        raise bad("kind", kind, str(list(KINDS)))
    if kind == "controller":
        extra = sorted(set(data) - {"description", "kind", "presets"})
        if name not in CONTROLLERS:
            raise ValueError(f"{path}: a controller recipe is named for its controller; allowed names: {list(CONTROLLERS)}")
        if extra:
            raise ValueError(f"{path}: a controller takes no {extra}; allowed: ['description', 'kind', 'presets']")
        return Recipe(name, description.strip(), kind, presets=_presets(data.get("presets"), bad), source=path)
    algo = data.get("algo")
    if algo not in ALGOS:
        raise bad("algo", algo, str(sorted(ALGOS)))
    hyperparams = _hyperparams(data.get("hyperparams"), "hyperparams", algo, path, bad)
    stages = _stages(data.get("stages"), algo, path, bad)
    average_from = data.get("average_from", 0.0)
    if isinstance(average_from, bool) or not isinstance(average_from, (int, float)) or not 0 <= average_from < 1:
        raise bad("average_from", average_from, "a number in [0, 1): the share of stage 1's budget to average from")
    try:
        view = parse_view(data.get("view"))
    except (ValueError, TypeError) as err:
        raise ValueError(f"{path}: view={data.get('view')!r} is invalid: {err}") from None
    presets = _presets(data.get("presets"), bad)
    return Recipe(name, description.strip(), kind, algo, presets, hyperparams, stages, float(average_from), view, path)


def _presets(value: Any, bad: Any) -> tuple[str, ...] | None:
    if value is None:
        return None
    if not isinstance(value, list) or not value or any(v not in SCENARIOS for v in value):
        raise bad("presets", value, f"a list of {sorted(SCENARIOS)}")
    return tuple(value)


def _hyperparams(value: Any, key: str, algo: str, path: Path, bad: Any) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise bad(key, value, "a mapping of hyperparameter: value")
    if "policy_kwargs" in value and not isinstance(value["policy_kwargs"], dict):
        raise bad(f"{key}.policy_kwargs", value["policy_kwargs"], "a YAML mapping (not a 'dict(...)' string)")
    if "n_timesteps" in value:
        raise bad(f"{key}.n_timesteps", value["n_timesteps"], "none: a stage's budget is its share of the preset's")
    try:
        check_arguments(algo, {k: v for k, v in value.items() if k not in ZOO_KEYS})
    except ValueError as err:
        raise ValueError(f"{path}: {key}: {err}") from None
    return dict(value)


def _stages(value: Any, algo: str, path: Path, bad: Any) -> tuple[Stage, ...]:
    if value is None:
        return (Stage(),)
    if not isinstance(value, list) or not value or not all(isinstance(s, dict) for s in value):
        raise bad("stages", value, f"a list of mappings of {list(STAGE_KEYS)}")
    stages, shares = [], 0.0
    for index, data in enumerate(value):
        key = f"stages[{index}]"
        unknown = sorted(set(data) - set(STAGE_KEYS))
        if unknown:
            raise bad(f"{key}", unknown, f"the keys {list(STAGE_KEYS)}")
        env = data.get("env")
        if env is not None and env not in SCENARIOS:
            raise bad(f"{key}.env", env, f"{sorted(SCENARIOS)} (or none: the preset)")
        last = index == len(value) - 1
        share = data.get("share")
        if share is not None and (isinstance(share, bool) or not isinstance(share, (int, float)) or not 0 < share <= 1):
            raise bad(f"{key}.share", share, "a number in (0, 1]")
        if share is None and not last:
            raise bad(f"{key}.share", share, "a number in (0, 1]: only the last stage takes the rest")
        if not last:
            shares += share
            if shares >= 1:
                raise bad(f"{key}.share", share, "shares that leave the last stage some of the budget (they sum to >= 1)")
        elif share is not None and not math.isclose(shares + share, 1.0):
            raise bad(f"{key}.share", share, f"the rest of the budget, {1 - shares:g} (or none)")
        start = data.get("start")
        if index == 0 and start is not None:
            raise bad(f"{key}.start", start, "none: stage 1 starts fresh")
        if index > 0 and start not in STARTS:
            raise bad(f"{key}.start", start, f"{list(STARTS)}: from the previous stage's actor or whole model")
        env_kwargs = data.get("env_kwargs") or {}
        if not isinstance(env_kwargs, dict):
            raise bad(f"{key}.env_kwargs", env_kwargs, "a mapping of RoundupConfig fields")
        try:
            make_config(env or "roundup-3v1", **env_kwargs)
        except (ValueError, TypeError) as err:
            raise ValueError(f"{path}: {key}.env_kwargs: {err}") from None
        hyperparams = _hyperparams(data.get("hyperparams"), f"{key}.hyperparams", algo, path, bad)
        stages.append(Stage(env, None if share is None else float(share), dict(env_kwargs), hyperparams, start))
    return tuple(stages)


def load_recipes(folder: str | Path | None = None) -> dict[str, Recipe]:
    """Every recipe: the files of ``folder`` (default: the installed ``zoo/recipes``) and every plain algorithm."""
    folder = Path(folder) if folder is not None else recipes_folder()
    found = {name: plain_recipe(name) for name in sorted(ALGOS)}
    for path in sorted(folder.glob("*.yml")):
        if path.stem in ALGOS:
            raise ValueError(f"{path}: a recipe cannot take the name of the algorithm {path.stem!r} (a plain recipe already)")
        found[path.stem] = load_recipe(path)
    return found


def get_recipe(name: str, folder: str | Path | None = None) -> Recipe:
    """The recipe ``name``; an unknown one is a ``ValueError`` listing every recipe."""
    known = load_recipes(folder)
    if name not in known:
        raise ValueError(f"unknown recipe {name!r}; allowed: {sorted(known)}")
    return known[name]


def trained_settings(name: str, folder: str | Path | None = None) -> tuple[str, dict[str, Any]]:
    """``(algo, -params)`` of a one-stage trained recipe on its preset (what ``train RECIPE`` and tuning
    read); a recipe of several stages, with a stage env of its own, or with a view is refused."""
    recipe = get_recipe(name, folder)
    if not recipe.trained:
        raise ValueError(f"{name!r} is a controller: there is nothing to train")
    (stage, *more) = recipe.stages
    if more or stage.env is not None or stage.env_kwargs or recipe.view is not None or recipe.average_from:
        raise ValueError(
            f"recipe {name!r} has stages, an env, a view or averaging of its own: `sb3-roundup compare {name}` runs it"
        )
    return recipe.algo, recipe.stage_hyperparams(0)

"""Hyperparameter tuning with Optuna, as rl-baselines3-zoo's ``--optimize`` does, on one machine or many.

Each trial draws a hyperparameter block from its algorithm's space (``sample_<algo>_params``, in the
vocabulary of ``zoo/hyperparams/<algo>.yml``), lays it over the algorithm's block for the env with
:func:`~sb3_roundup.zoo.hyperparams.build_experiment`, trains for ``n_timesteps`` agent-steps and
evaluates ``n_evaluations`` times, evenly spaced, on held-out episodes (seeded from
:data:`~sb3_roundup.zoo.callbacks.EVAL_SEED`, never a training arena's seed). Every evaluation is
reported to the trial, so the pruner can stop a hopeless trial early; the last one is the
trial's value.

The value is the success rate, tie-broken by the team reward: ``success_rate + bonus`` with the
bonus in ``(0, 0.5 / eval_episodes)``, a squashed mean team reward per UAV and step (see
:func:`objective_value`). One episode more or less of success always outweighs any reward
difference, while among trials of equal success (all zero, early in a short budget) the sampler
still learns which ones came closer. Success rate and team reward are kept apart in each trial's
user attributes.

Where the study lives (``storage``):

* nothing: a SQLite file ``<log_folder>/<algo>/optuna/<study_name>/study.db``, for one worker;
* an RDB URL (``postgresql://user:pass@host/db``, ``mysql://...``, ``sqlite:///path.db``): every
  worker on every machine that opens it with the same ``study_name`` joins the same study;
* a path ending in ``.log``: an Optuna journal file, for workers on machines sharing a disk.

A worker is one process calling :func:`optimize`; each runs ``n_trials`` trials of the shared study,
so W workers asked for N trials each make W x N trials (or stop at ``max_total_trials``). The
study keeps the setting it was created with (algorithm, env, budget, evaluation) and refuses a
worker that brings another one, whose trials could not be compared.

What a run writes into ``<log_folder>/<algo>/optuna/<study_name>/``: ``best.yml`` (the best trial's
block, ready for ``zoo/hyperparams/<algo>.yml``) and ``trials.csv`` (every trial of the study).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import os
import random
import socket
import time
import warnings
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import optuna
import torch as th
import yaml
from optuna.distributions import BaseDistribution, CategoricalDistribution, FloatDistribution, IntDistribution
from optuna.pruners import BasePruner, MedianPruner, NopPruner, SuccessiveHalvingPruner
from optuna.samplers import BaseSampler, RandomSampler, TPESampler
from optuna.trial import FrozenTrial, Trial, TrialState
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnv, VecMonitor

from sb3_roundup.atomic import atomic_file
from sb3_roundup.env.config import make_config
from sb3_roundup.env.vec_env import make_vec_env
from sb3_roundup.evaluation import EpisodeStats, model_policy, run_episodes
from sb3_roundup.zoo.algos import algo_class
from sb3_roundup.zoo.callbacks import EVAL_SEED
from sb3_roundup.zoo.hyperparams import Experiment, build_experiment

#: Arenas stepped together; the space stays within what two CPU cores step efficiently.
N_ENVS = (4, 8, 16, 32)
#: Joint transitions (whole arenas) for GCMSA / MADDPG, agent transitions for the SB3 algorithms.
BATCH_SIZES = (64, 128, 256, 512)
GAMMAS = (0.9, 0.95, 0.98, 0.99)
#: VecEnv steps between updates, and gradient steps per update.
TRAIN_FREQS = (1, 2, 4, 8)
GRADIENT_STEPS = (1, 2, 4)
#: Hidden width of the two-layer MLPs of MADDPG and the SB3 algorithms.
NET_WIDTHS = (64, 128, 192, 256)
#: GCMSA's attention: every width is a multiple of every head count, so any draw builds.
EMBED_DIMS = (32, 64, 128)
N_HEADS = (1, 2, 4, 8)
GCMSA_HIDDEN = (64, 128, 256)
LATENT_DIMS = (4, 8, 16)

SAMPLERS = ("tpe", "random", "cmaes")
PRUNERS = ("median", "halving", "none")


# ------------------------------------------------------------------ search spaces
def _learning_rate(trial: Trial) -> float:
    return trial.suggest_float("learning_rate", 1e-4, 3e-3, log=True)


def _off_policy_common(trial: Trial) -> dict[str, Any]:
    """What every off-policy algorithm tunes alike: rate, batch, discount, update schedule, arenas."""
    return {
        "n_envs": trial.suggest_categorical("n_envs", N_ENVS),
        "learning_rate": _learning_rate(trial),
        "batch_size": trial.suggest_categorical("batch_size", BATCH_SIZES),
        "gamma": trial.suggest_categorical("gamma", GAMMAS),
        "train_freq": trial.suggest_categorical("train_freq", TRAIN_FREQS),
        "gradient_steps": trial.suggest_categorical("gradient_steps", GRADIENT_STEPS),
    }


def _exploration(trial: Trial) -> dict[str, Any]:
    """Gaussian exploration noise on actions in [-1, 1], through the zoo's noise keys."""
    return {"noise_type": "normal", "noise_std": trial.suggest_float("noise_std", 0.03, 0.5, log=True)}


def _mlp(trial: Trial) -> str:
    width = trial.suggest_categorical("net_width", NET_WIDTHS)
    return f"dict(net_arch=[{width}, {width}])"


def sample_gcmsa_params(trial: Trial) -> dict[str, Any]:
    """GCMSA: the shared off-policy space, exploration noise, the three cognitive-dissonance weights
    (the paper's 0.5 / 0.2 / 0.8 lie inside [0, 1]) and the attention policy's size."""
    embed_dim = trial.suggest_categorical("embed_dim", EMBED_DIMS)
    n_heads = trial.suggest_categorical("n_heads", N_HEADS)
    hidden = trial.suggest_categorical("hidden", GCMSA_HIDDEN)
    latent_dim = trial.suggest_categorical("latent_dim", LATENT_DIMS)
    return {
        **_off_policy_common(trial),
        **_exploration(trial),
        "alpha": trial.suggest_float("alpha", 0.0, 1.0),
        "lambda_scd": trial.suggest_float("lambda_scd", 0.0, 1.0),
        "beta": trial.suggest_float("beta", 0.0, 1.0),
        "policy_kwargs": f"dict(embed_dim={embed_dim}, n_heads={n_heads}, net_arch=[{hidden}], latent_dim={latent_dim})",
    }


def sample_maddpg_params(trial: Trial) -> dict[str, Any]:
    """MADDPG: GCMSA's space without the GCMSA-only terms, the MLP width in place of the attention's."""
    return {**_off_policy_common(trial), **_exploration(trial), "policy_kwargs": _mlp(trial)}


def sample_td3_params(trial: Trial) -> dict[str, Any]:
    """TD3 (parameter-shared independent learners): MADDPG's space."""
    return {**_off_policy_common(trial), **_exploration(trial), "policy_kwargs": _mlp(trial)}


def sample_ddpg_params(trial: Trial) -> dict[str, Any]:
    """DDPG: MADDPG's space."""
    return {**_off_policy_common(trial), **_exploration(trial), "policy_kwargs": _mlp(trial)}


def sample_sac_params(trial: Trial) -> dict[str, Any]:
    """SAC: the shared off-policy space and width; it explores through its entropy, so no action noise."""
    return {**_off_policy_common(trial), "policy_kwargs": _mlp(trial)}


def sample_tqc_params(trial: Trial) -> dict[str, Any]:
    """TQC: SAC's space and the quantiles dropped per critic (its own bias control)."""
    return {
        **sample_sac_params(trial),
        "top_quantiles_to_drop_per_net": trial.suggest_int("top_quantiles_to_drop_per_net", 0, 5),
    }


def sample_ppo_params(trial: Trial) -> dict[str, Any]:
    """PPO: rollout length, minibatch, epochs, discount and GAE, clipping, entropy, width, arenas.

    Minibatches of at most 256 divide every rollout (n_steps x n_envs x N agents, with n_steps and
    n_envs powers of two of at least 64 and 4), so no minibatch is truncated.
    """
    return {
        "n_envs": trial.suggest_categorical("n_envs", N_ENVS),
        "learning_rate": _learning_rate(trial),
        "n_steps": trial.suggest_categorical("n_steps", (64, 128, 256, 512)),
        "batch_size": trial.suggest_categorical("batch_size", (64, 128, 256)),
        "n_epochs": trial.suggest_categorical("n_epochs", (5, 10, 20)),
        "gamma": trial.suggest_categorical("gamma", GAMMAS),
        "gae_lambda": trial.suggest_categorical("gae_lambda", (0.9, 0.95, 0.98)),
        "clip_range": trial.suggest_categorical("clip_range", (0.1, 0.2, 0.3)),
        "ent_coef": trial.suggest_float("ent_coef", 1e-6, 1e-2, log=True),
        "policy_kwargs": _mlp(trial),
    }


def sample_mappo_params(trial: Trial) -> dict[str, Any]:
    """MAPPO: PPO's space (rollout length, epochs, discount and GAE, clipping, entropy, arenas), the
    minibatches per epoch, the initial exploration std, and GCMSA's attention sizes for its networks.

    ``batch_size`` counts arena-steps: a rollout of n_steps x n_envs of them (powers of two, at least
    32 x 4) cut into 1 to 8 minibatches, which always divide it.
    """
    n_envs = trial.suggest_categorical("n_envs", N_ENVS)
    n_steps = trial.suggest_categorical("n_steps", (32, 64, 128))
    n_minibatches = trial.suggest_categorical("n_minibatches", (1, 2, 4, 8))
    embed_dim = trial.suggest_categorical("embed_dim", EMBED_DIMS)
    n_heads = trial.suggest_categorical("n_heads", N_HEADS)
    hidden = trial.suggest_categorical("hidden", GCMSA_HIDDEN)
    log_std_init = trial.suggest_float("log_std_init", -1.5, 0.0)
    policy_kwargs = f"dict(embed_dim={embed_dim}, n_heads={n_heads}, net_arch=[{hidden}], log_std_init={log_std_init})"
    return {
        "n_envs": n_envs,
        "learning_rate": _learning_rate(trial),
        "n_steps": n_steps,
        "batch_size": n_steps * n_envs // n_minibatches,
        "n_epochs": trial.suggest_categorical("n_epochs", (5, 10, 15)),
        "gamma": trial.suggest_categorical("gamma", GAMMAS),
        "gae_lambda": trial.suggest_categorical("gae_lambda", (0.9, 0.95, 0.98)),
        "clip_range": trial.suggest_categorical("clip_range", (0.1, 0.2, 0.3)),
        "ent_coef": trial.suggest_float("ent_coef", 1e-6, 1e-2, log=True),
        "policy_kwargs": policy_kwargs,
    }


#: The search space of each algorithm ``sb3-roundup train`` knows.
HYPERPARAMS_SAMPLER: dict[str, Callable[[Trial], dict[str, Any]]] = {
    "gcmsa": sample_gcmsa_params,
    "maddpg": sample_maddpg_params,
    "mappo": sample_mappo_params,
    "td3": sample_td3_params,
    "sac": sample_sac_params,
    "ddpg": sample_ddpg_params,
    "ppo": sample_ppo_params,
    "tqc": sample_tqc_params,
}


# ------------------------------------------------------------------ the objective
def objective_value(success_rate: float, team_reward: float, n_episodes: int, reward_scale: float) -> float:
    """A trial's value: the success rate, with a tie-break by team reward worth less than one episode.

    ``bonus = (0.5 / n_episodes) * (1 + tanh(team_reward / reward_scale)) / 2`` lies in
    ``(0, 0.5 / n_episodes)``: success rates differ by at least ``1 / n_episodes``, so the order by
    success is never changed, only the ties are broken. ``reward_scale`` is the episode length x
    the UAVs, making the squashed quantity the mean reward per UAV and step (random play on the 3v1
    preset scores about -0.6 over 200 steps, -0.9 over 20).
    """
    bonus = 0.5 / n_episodes * (1.0 + math.tanh(team_reward / reward_scale)) / 2.0
    return float(success_rate + bonus)


class TrialEvalCallback(BaseCallback):
    """Evaluate ``n_evaluations`` times, evenly spaced over ``n_timesteps``; report each to the trial and
    stop training when the pruner says so (rl-baselines3-zoo's ``TrialEvalCallback``, in agent-steps).

    The k-th evaluation is due once ``k * n_timesteps / n_evaluations`` agent-steps are trained, and is
    reported as step k, so trials with other ``n_envs`` (another step granularity) are compared at the
    same points. If one VecEnv step crosses several due points, one evaluation serves them all.
    """

    def __init__(
        self,
        trial: Trial,
        experiment: Experiment,
        n_timesteps: int,
        n_evaluations: int,
        n_episodes: int,
        verbose: int = 0,
    ) -> None:
        super().__init__(verbose)
        self.trial, self.experiment = trial, experiment
        self.n_timesteps, self.n_evaluations, self.n_episodes = n_timesteps, n_evaluations, n_episodes
        config = make_config(experiment.env_id, **experiment.env_kwargs)
        self.reward_scale = float(config.max_steps * config.n_uavs)
        self.done = 0  # evaluations reported
        self.is_pruned = False
        self.last_value = -math.inf
        self.last_stats: EpisodeStats | None = None

    def due(self, k: int) -> int:
        """Agent-steps after which the k-th evaluation (1-based) is made."""
        return math.ceil(k * self.n_timesteps / self.n_evaluations)

    def _on_step(self) -> bool:
        if self.done >= self.n_evaluations or self.num_timesteps < self.due(self.done + 1):
            return True
        return self.evaluate()

    def evaluate(self) -> bool:
        """Evaluate now for every due point passed; report; return False when the trial is to be pruned."""
        stats = run_episodes(
            self.experiment.env_id,
            model_policy(self.model),
            self.n_episodes,
            seed=EVAL_SEED,
            **self.experiment.env_kwargs,
        )
        self.last_stats = stats
        self.last_value = objective_value(
            stats.success_rate, float(stats.team_reward.mean()), self.n_episodes, self.reward_scale
        )
        while self.done < self.n_evaluations and self.num_timesteps >= self.due(self.done + 1):
            self.done += 1
            self.trial.report(self.last_value, self.done)
        if self.verbose:
            print(
                f"  trial {self.trial.number}: evaluation {self.done}/{self.n_evaluations} at {self.num_timesteps:,} "
                f"agent-steps: success {stats.success_rate:.2f}, team reward {stats.team_reward.mean():.1f}",
                flush=True,
            )
        if self.trial.should_prune():
            self.is_pruned = True
            return False
        return True


#: Parameters of the spaces that only shape ``policy_kwargs``: not drawn when ``policy_kwargs`` is fixed.
POLICY_PARAMS = ("embed_dim", "n_heads", "hidden", "latent_dim", "net_width", "log_std_init")


class _FixedKeys:
    """A trial whose ``suggest_*`` returns the fixed value of a key the caller fixed (``overrides``),
    without drawing it: the study's parameters are then only what is really tuned.

    A space's parameter is named as its hyperparameter key (``learning_rate``, ``n_envs``, ...), except
    the sizes in :data:`POLICY_PARAMS`, which are skipped (their first choice, discarded with the
    ``policy_kwargs`` they would have made) when ``policy_kwargs`` is fixed.
    """

    def __init__(self, trial: Trial, fixed: dict[str, Any]) -> None:
        self._trial, self._fixed = trial, fixed

    def __getattr__(self, name: str) -> Any:
        return getattr(self._trial, name)

    def _skip(self, name: str) -> bool:
        return name in self._fixed or (name in POLICY_PARAMS and "policy_kwargs" in self._fixed)

    def suggest_categorical(self, name: str, choices: Any) -> Any:
        return (self._fixed.get(name, choices[0])) if self._skip(name) else self._trial.suggest_categorical(name, choices)

    def suggest_float(self, name: str, low: float, high: float, **kwargs: Any) -> float:
        return self._fixed.get(name, low) if self._skip(name) else self._trial.suggest_float(name, low, high, **kwargs)

    def suggest_int(self, name: str, low: int, high: int, **kwargs: Any) -> int:
        return self._fixed.get(name, low) if self._skip(name) else self._trial.suggest_int(name, low, high, **kwargs)


class _SpaceRecorder:
    """A stand-in trial that records the distribution of every parameter a search space suggests."""

    def __init__(self) -> None:
        self.distributions: dict[str, BaseDistribution] = {}

    def suggest_categorical(self, name: str, choices: Any) -> Any:
        self.distributions[name] = CategoricalDistribution(choices)
        return choices[0]

    def suggest_float(self, name: str, low: float, high: float, *, log: bool = False, step: float | None = None) -> float:
        self.distributions[name] = FloatDistribution(low, high, log=log, step=step)
        return low

    def suggest_int(self, name: str, low: int, high: int, *, log: bool = False, step: int = 1) -> int:
        self.distributions[name] = IntDistribution(low, high, log=log, step=step)
        return low


def tuned_distributions(algo: str, overrides: dict[str, Any] | None = None) -> dict[str, BaseDistribution]:
    """The parameters a study of ``algo`` tunes with these ``overrides`` fixed, and their ranges."""
    recorder = _SpaceRecorder()
    HYPERPARAMS_SAMPLER[algo](_FixedKeys(recorder, dict(overrides or {})))  # type: ignore[arg-type]
    return recorder.distributions


def check_enqueued(params: dict[str, Any], distributions: dict[str, BaseDistribution]) -> None:
    """Refuse an enqueued trial that names a parameter the study does not tune, or leaves its range.

    :raises ValueError: naming the parameter, its value and what is allowed.
    """
    for name, value in params.items():
        if name not in distributions:
            raise ValueError(f"enqueued parameter {name!r} is not tuned by this study: it tunes {sorted(distributions)}")
        dist = distributions[name]
        if isinstance(dist, CategoricalDistribution):
            if value not in dist.choices:
                raise ValueError(f"enqueued {name}={value!r} is not one of the choices {list(dist.choices)}")
        elif not (isinstance(value, (int, float)) and dist.low <= value <= dist.high):  # type: ignore[attr-defined]
            raise ValueError(f"enqueued {name}={value!r} is outside [{dist.low}, {dist.high}]")  # type: ignore[attr-defined]


def _trial_env(experiment: Experiment, seed: int) -> VecEnv:
    """The training arenas of a trial (arena k seeded with seed + k, as ``make_training_env`` does),
    monitored in memory only: a study's hundreds of trials leave no monitor files."""
    env = make_vec_env(experiment.env_id, experiment.n_envs, seed, step_infos="episode_end", **experiment.env_kwargs)
    return VecMonitor(env, info_keywords=("is_success",))


def _jsonable(value: Any) -> Any:
    """The block as JSON can store it in a trial's user attributes (tuples become lists)."""
    return json.loads(json.dumps(value, default=str))


def _name(choice: str | object) -> str:
    return choice if isinstance(choice, str) else type(choice).__name__


def worker_id() -> str:
    """``host:pid``, the worker a trial ran on (kept in its ``worker`` user attribute)."""
    return f"{socket.gethostname()}:{os.getpid()}"


# ------------------------------------------------------------------ storage, sampler, pruner
def shown_url(url: str) -> str:
    """The URL with its password masked, for messages."""
    try:
        from sqlalchemy.engine import make_url

        return make_url(url).render_as_string(hide_password=True)
    except Exception:  # noqa: BLE001 - an unparsable URL is shown as given
        return url


def _first_line(err: BaseException) -> str:
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    return f"{type(err).__name__}: {lines[0]}" if lines else type(err).__name__


def open_storage(storage: str | None, default_path: Path) -> optuna.storages.BaseStorage:
    """The study's storage: ``storage`` as an RDB URL or a ``.log`` journal file, else SQLite at ``default_path``.

    :raises ValueError: in one line naming the storage, if it cannot be opened (unreachable server, bad
        credentials, missing database driver, unwritable file).
    """
    if storage is None:
        default_path.parent.mkdir(parents=True, exist_ok=True)
        storage = f"sqlite:///{default_path.resolve()}"
    if "://" not in storage:
        if not storage.endswith(".log"):
            raise ValueError(
                f"storage {storage!r} is neither a database URL (postgresql://, mysql://, sqlite:///) "
                "nor a journal file (a path ending in .log)"
            )
        from optuna.storages.journal import JournalFileBackend

        try:
            Path(storage).parent.mkdir(parents=True, exist_ok=True)
            return optuna.storages.JournalStorage(JournalFileBackend(storage))
        except OSError as err:
            raise ValueError(f"cannot open the Optuna journal file {storage}: {_first_line(err)}") from None
    shown = shown_url(storage)
    storage = _with_postgres_driver(storage)
    dialect = storage.split("://", 1)[0].split("+", 1)[0].lower()
    engine_kwargs: dict[str, Any] = {}
    heartbeat: dict[str, Any] = {}
    if dialect == "sqlite":
        # Several local workers on one file: wait for a lock rather than fail with "database is locked".
        engine_kwargs["connect_args"] = {"timeout": 60}
    elif dialect in ("postgresql", "postgres", "mysql", "mariadb"):
        engine_kwargs["connect_args"] = {"connect_timeout": 10}
        engine_kwargs["pool_pre_ping"] = True
        # A worker killed mid-trial stops beating: its trial is marked FAIL instead of RUNNING forever.
        heartbeat = {"heartbeat_interval": 60, "grace_period": 180}
    for attempt in range(_OPEN_ATTEMPTS):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)  # heartbeat_interval
                return optuna.storages.RDBStorage(storage, engine_kwargs=engine_kwargs, **heartbeat)
        except ImportError as err:
            missing = err.__cause__ or err  # Optuna wraps the driver's ModuleNotFoundError
            hint = ": pip install psycopg2-binary (or 'psycopg[binary]')" if dialect == "postgresql" else ""
            raise ValueError(
                f"cannot open the Optuna storage {shown}: its database driver is missing ({missing}){hint}"
            ) from None
        except Exception as err:  # noqa: BLE001 - SQLAlchemy and the drivers raise many types; the user needs one line
            if _creation_race(err) and attempt + 1 < _OPEN_ATTEMPTS:
                time.sleep(0.2 + random.random() * attempt)
                continue
            raise ValueError(f"cannot open the Optuna storage {shown}: {_first_line(err)}") from None
    raise AssertionError("unreachable")


def _with_postgres_driver(url: str) -> str:
    """``postgresql://`` (or ``postgres://``) with the PostgreSQL driver that is installed named in it.

    SQLAlchemy 2.0 reads a bare ``postgresql://`` as psycopg2, 2.1 as psycopg 3: naming the installed one
    makes either package work with either SQLAlchemy. A URL that names its driver is left as it is.
    """
    import importlib.util

    scheme, sep, rest = url.partition("://")
    if scheme.lower() not in ("postgresql", "postgres"):
        return url
    for module, driver in (("psycopg", "psycopg"), ("psycopg2", "psycopg2")):
        if importlib.util.find_spec(module) is not None:
            return f"postgresql+{driver}{sep}{rest}"
    return f"postgresql{sep}{rest}"


#: Tries to open an RDB storage that other workers are creating at the same moment.
_OPEN_ATTEMPTS = 5


def _creation_race(err: Exception) -> bool:
    """Whether ``err`` is another worker creating the same tables at the same moment (Optuna creates its
    schema on first use, and two fresh workers race: "table ... already exists", a duplicate
    ``alembic_version`` row, or a lock held meanwhile). An unreachable server is no race: it fails at once."""
    text = str(err)
    return type(err).__name__ == "IntegrityError" or "already exists" in text or "database is locked" in text


def make_sampler(name: str | BaseSampler, seed: int | None, n_startup_trials: int) -> BaseSampler:
    """``tpe`` (multivariate TPE after ``n_startup_trials`` random ones), ``random`` or ``cmaes``.

    :raises ValueError: for another name, or ``cmaes`` without its ``cmaes`` package.
    """
    if isinstance(name, BaseSampler):
        return name
    if name == "tpe":
        return TPESampler(n_startup_trials=n_startup_trials, seed=seed)
    if name == "random":
        return RandomSampler(seed=seed)
    if name == "cmaes":
        import importlib.util

        if importlib.util.find_spec("cmaes") is None:
            raise ValueError("sampler 'cmaes' needs the cmaes package: pip install cmaes (or use --sampler tpe)")
        from optuna.samplers import CmaEsSampler

        # CMA-ES handles the continuous parameters; the categorical ones are drawn at random.
        return CmaEsSampler(n_startup_trials=n_startup_trials, seed=seed, warn_independent_sampling=False)
    raise ValueError(f"sampler {name!r} is unknown; allowed: {list(SAMPLERS)}")


def make_pruner(name: str | BasePruner, n_startup_trials: int, n_evaluations: int) -> BasePruner:
    """``median``, ``halving`` or ``none``, as rl-zoo (or an Optuna pruner, as it is).

    ``median`` prunes a trial below the median of the others at the same evaluation, once
    ``n_startup_trials`` trials have finished and past the first third of the evaluations (steps are
    1-based: evaluations 1 .. n_evaluations // 3 are never pruned). ``halving`` is successive halving
    from the first evaluation on, keeping a quarter at each rung.
    """
    if isinstance(name, BasePruner):
        return name
    if name == "median":
        return MedianPruner(n_startup_trials=n_startup_trials, n_warmup_steps=n_evaluations // 3 + 1)
    if name == "halving":
        return SuccessiveHalvingPruner(min_resource=1, reduction_factor=4, min_early_stopping_rate=0)
    if name == "none":
        return NopPruner()
    raise ValueError(f"pruner {name!r} is unknown; allowed: {list(PRUNERS)}")


# ------------------------------------------------------------------ reports
def best_block(study: optuna.Study, algo: str, env_id: str, n_timesteps: int) -> str | None:
    """The best trial's hyperparameters as a ``zoo/hyperparams/<algo>.yml`` block keyed by ``env_id``
    (``None`` if no trial has completed).

    The block is the whole merged block the trial trained with (the file's, the overrides and the
    sampled keys), so it can replace the env's block as it is, or be passed back to
    ``build_experiment(..., overrides=...)``.
    """
    complete = [t for t in study.trials if t.state == TrialState.COMPLETE]
    if not complete:
        return None
    best = study.best_trial
    states = [t.state for t in study.trials]
    counts = ", ".join(f"{states.count(s)} {s.name.lower()}" for s in TrialState if states.count(s))
    success, reward = best.user_attrs.get("success_rate"), best.user_attrs.get("team_reward")
    tuned = ", ".join(sorted(best.user_attrs.get("sampled", {})))
    header = [
        f"# From Optuna study {study.study_name!r}: trial {best.number}, the best of {len(states)} trials ({counts}),",
        f"# {n_timesteps:,} agent-steps per trial; success rate {success} (team reward {reward:.1f}) over "
        f"{best.user_attrs.get('eval_episodes')} held-out episodes, value {best.value:.4f}.",
        f"# Keys drawn from the search space: {tuned}.",
    ]
    body = yaml.safe_dump({env_id: best.user_attrs["block"]}, sort_keys=False, default_flow_style=None)
    return "\n".join(header) + "\n" + body


def write_trials_csv(study: optuna.Study, path: Path) -> None:
    """Every trial of the study, one row each: state, value, success, reward, worker, seed, params."""
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(
        ["number", "state", "value", "success_rate", "team_reward", "evaluations", "worker", "seed", "seconds", "params"]
    )
    for t in study.trials:
        seconds = (t.datetime_complete - t.datetime_start).total_seconds() if t.datetime_complete and t.datetime_start else ""
        writer.writerow(
            [
                t.number,
                t.state.name,
                "" if t.value is None else t.value,
                t.user_attrs.get("success_rate", ""),
                t.user_attrs.get("team_reward", ""),
                len(t.intermediate_values),
                t.user_attrs.get("worker", ""),
                t.user_attrs.get("seed", ""),
                f"{seconds:.1f}" if seconds != "" else "",
                json.dumps(t.params, sort_keys=True),
            ]
        )
    with atomic_file(path, mode="w") as file:
        file.write(buffer.getvalue())


def _print_trial(study: optuna.Study, trial: FrozenTrial) -> None:
    attrs = trial.user_attrs
    seconds = (trial.datetime_complete - trial.datetime_start).total_seconds() if trial.datetime_complete else 0.0
    where = f"{len(trial.intermediate_values)} evaluation(s)"
    if trial.state == TrialState.COMPLETE:
        outcome = (
            f"value {trial.value:.4f} (success {attrs.get('success_rate'):.2f}, team reward {attrs.get('team_reward'):.1f})"
        )
    elif "error" in attrs:
        outcome = f"pruned, bad combination: {attrs['error']}"
    else:
        outcome = f"{trial.state.name.lower()} after {where}"
    print(f"trial {trial.number} [{attrs.get('worker', '?')}] {outcome}, {seconds:.0f} s; params {trial.params}", flush=True)


# ------------------------------------------------------------------ the study
@dataclass(frozen=True)
class TuningSetting:
    """What makes the trials of a study comparable; a worker joining a study must bring the same."""

    algo: str
    env_id: str
    n_timesteps: int
    n_evaluations: int
    eval_episodes: int
    env_kwargs: dict[str, Any]
    overrides: dict[str, Any]


def optimize(
    algo: str,
    env_id: str,
    *,
    n_trials: int,
    n_timesteps: int | None,
    n_jobs: int = 1,
    sampler: str | BaseSampler = "tpe",
    pruner: str | BasePruner = "median",
    n_evaluations: int = 4,
    study_name: str | None = None,
    storage: str | None = None,
    log_folder: str | Path = "logs",
    seed: int = 0,
    eval_episodes: int = 50,
    env_kwargs: dict[str, Any] | None = None,
    overrides: dict[str, Any] | None = None,
    hyperparams_folder: str | Path | None = None,
    n_startup_trials: int = 10,
    max_total_trials: int | None = None,
    enqueue: list[dict[str, Any]] | None = None,
    device: str = "cpu",
    verbose: int = 1,
    worker: str | None = None,
) -> optuna.Study:
    """Run ``n_trials`` trials of the Optuna study ``study_name`` (created, or joined if it exists).

    :param algo: one of :data:`~sb3_roundup.zoo.algos.ALGOS`; its space is ``HYPERPARAMS_SAMPLER[algo]``.
    :param env_id: the scenario.
    :param n_trials: trials this worker runs (every worker of a shared study runs its own ``n_trials``).
    :param n_timesteps: agent-steps each trial trains; ``None``: the hyperparameter block's ``n_timesteps``.
    :param n_jobs: trials run at once in this process, in threads (they share its cores and the GIL:
        several worker processes on one storage use the cores better).
    :param sampler: ``tpe``, ``random``, ``cmaes`` (needs the ``cmaes`` package) or an Optuna sampler.
    :param pruner: ``median``, ``halving``, ``none`` or an Optuna pruner.
    :param n_evaluations: evaluations per trial, evenly spaced; each is reported for pruning.
    :param study_name: default ``<algo>_<env_id>``; the same name on the same storage is the same study.
    :param storage: an RDB URL, a journal file path ending in ``.log``, or ``None`` for the SQLite file
        ``<log_folder>/<algo>/optuna/<study_name>/study.db``.
    :param log_folder: where ``<algo>/optuna/<study_name>/`` (best.yml, trials.csv) goes.
    :param seed: trial k trains with seed ``seed + k`` (model, and training arena j with seed + k + j),
        so a trial reruns exactly from its parameters and number (with ``n_jobs=1``: threads share
        the global random state). The sampler is seeded with ``seed`` for the default storage; on an
        explicit storage, shared by workers, with ``seed`` and the worker's id, so that two workers
        never draw the same points.
    :param eval_episodes: held-out episodes per evaluation, seeded ``EVAL_SEED + k``.
    :param env_kwargs: RoundupConfig overrides of the env trained and evaluated on.
    :param overrides: hyperparameters laid over the file's block and fixed: a key given here is not
        tuned, even if the space has it (e.g. ``{"learning_starts": 1000}``).
    :param hyperparams_folder: read ``<algo>.yml`` from here instead of the shipped files.
    :param n_startup_trials: random trials before TPE models the space; trials before the median
        pruner prunes.
    :param max_total_trials: stop this worker once the study has that many finished or running
        trials (all workers together), whatever ``n_trials`` says.
    :param enqueue: parameter sets (names as in ``trials.csv``) to try before the sampler's own, as the
        first of this worker's ``n_trials``; the parameters a set leaves out are sampled. A set the
        study already holds is not added again, so a rerun does not repeat it. For trying one
        algorithm's best settings on another, so no study misses a region another one found.
    :param device: torch device of the models.
    :param verbose: 0 quiet; 1 a line per trial and the summary; 2 also every evaluation and SB3's logs.
    :param worker: this worker's name in its trials' ``worker`` attribute, which also seeds its sampler
        (default ``host:pid``; a Ray task names itself, as one process may run several workers in turn).
    :return: the study (``study.best_trial``, ``study.trials``, ...).
    :raises ValueError: for an unknown algorithm, env, sampler or pruner, a bad hyperparameter file,
        override or enqueued parameter, an unreachable storage (one line naming it), or a study made with another setting.
    """
    algo_class(algo)
    if n_trials < 1 or n_jobs < 1 or n_evaluations < 1 or eval_episodes < 1:
        raise ValueError(
            f"n_trials={n_trials}, n_jobs={n_jobs}, n_evaluations={n_evaluations}, eval_episodes={eval_episodes}: "
            "each must be >= 1"
        )
    env_kwargs, overrides = dict(env_kwargs or {}), dict(overrides or {})
    base = build_experiment(algo, env_id, overrides, env_kwargs, hyperparams_folder)  # bad files and overrides fail now
    n_timesteps = base.n_timesteps if n_timesteps is None else int(n_timesteps)
    distributions = tuned_distributions(algo, overrides)
    for params in enqueue or []:
        check_enqueued(params, distributions)
    if n_timesteps < n_evaluations:
        raise ValueError(f"n_timesteps={n_timesteps} is invalid: must be >= n_evaluations={n_evaluations}")
    study_name = study_name or f"{algo}_{env_id}"
    folder = Path(log_folder) / algo / "optuna" / study_name
    worker = worker or worker_id()
    setting = TuningSetting(algo, env_id, n_timesteps, n_evaluations, eval_episodes, env_kwargs, overrides)
    verbosity = optuna.logging.get_verbosity()
    threads = th.get_num_threads()
    optuna.logging.set_verbosity(optuna.logging.WARNING)  # our own line per trial instead of Optuna's
    th.set_num_threads(1)
    try:
        study = open_study(
            study_name,
            storage,
            folder / "study.db",
            make_sampler(sampler, seed if storage is None else seed + zlib.crc32(worker.encode()) % 2**31, n_startup_trials),
            make_pruner(pruner, n_startup_trials, n_evaluations),
            setting,
        )
        for params in enqueue or []:
            study.enqueue_trial(params, skip_if_exists=True)
        objective = _objective(setting, hyperparams_folder, seed, device, verbose, worker)
        callbacks: list[Callable[[optuna.Study, FrozenTrial], None]] = [_print_trial] if verbose else []
        if max_total_trials is not None:
            counted = (TrialState.COMPLETE, TrialState.PRUNED, TrialState.RUNNING)  # rl-zoo's count: failed ones are not
            callbacks.append(optuna.study.MaxTrialsCallback(max_total_trials, states=counted))
            n_trials = min(n_trials, max(0, max_total_trials - len(study.get_trials(deepcopy=False, states=counted))))
        if verbose:
            where = f"SQLite {folder / 'study.db'}" if storage is None else shown_url(storage)
            print(
                f"optimizing {algo} on {env_id}: study {study_name!r} in {where}, {n_trials} trial(s) of "
                f"{n_timesteps:,} agent-steps here (worker {worker}), {n_evaluations} evaluations of "
                f"{eval_episodes} episodes each, sampler {_name(sampler)}, pruner {_name(pruner)}",
                flush=True,
            )
        try:
            if n_trials > 0:
                study.optimize(objective, n_trials=n_trials, n_jobs=n_jobs, callbacks=callbacks, gc_after_trial=True)
        except KeyboardInterrupt:
            print("\ninterrupted: the trials finished so far are kept in the study", flush=True)
        _summarise(study, algo, env_id, n_timesteps, folder, verbose)
    finally:
        th.set_num_threads(threads)
        optuna.logging.set_verbosity(verbosity)
    return study


def open_study(
    study_name: str,
    storage: str | None,
    default_path: Path,
    sampler: BaseSampler,
    pruner: BasePruner,
    setting: TuningSetting,
) -> optuna.Study:
    """Create the study, or join it if it exists, and check it was made with the same ``setting``.

    :raises ValueError: if the storage cannot be opened, or the study holds trials of another setting
        (another budget, env or evaluation: their values could not be compared).
    """
    study = optuna.create_study(
        storage=open_storage(storage, default_path),
        sampler=sampler,
        pruner=pruner,
        study_name=study_name,
        direction="maximize",
        load_if_exists=True,
    )
    mine = _jsonable(dataclasses.asdict(setting))
    known = study.user_attrs.get("setting")
    if known is None:
        study.set_user_attr("setting", mine)
    elif known != mine:
        changed = sorted(k for k in mine if known.get(k) != mine[k])
        raise ValueError(
            f"study {study_name!r} was made with {', '.join(f'{k}={known.get(k)!r}' for k in changed)}; "
            f"this worker brings {', '.join(f'{k}={mine[k]!r}' for k in changed)}: use another study name"
        )
    return study


def _objective(
    setting: TuningSetting, hyperparams_folder: str | Path | None, seed: int, device: str, verbose: int, worker: str
) -> Callable[[Trial], float]:
    """The function Optuna calls per trial: sample, build, train with evaluations, return the last value."""
    algo, env_id, n_timesteps, n_evaluations = setting.algo, setting.env_id, setting.n_timesteps, setting.n_evaluations
    eval_episodes, env_kwargs, overrides = setting.eval_episodes, setting.env_kwargs, setting.overrides
    cls = algo_class(algo)
    space = HYPERPARAMS_SAMPLER[algo]

    def objective(trial: Trial) -> float:
        trial_seed = seed + trial.number
        trial.set_user_attr("worker", worker)
        trial.set_user_attr("seed", trial_seed)
        trial.set_user_attr("eval_episodes", eval_episodes)
        sampled = {k: v for k, v in space(_FixedKeys(trial, overrides)).items() if k not in overrides}  # type: ignore[arg-type]
        trial.set_user_attr("sampled", _jsonable(sampled))
        env: VecEnv | None = None
        try:
            experiment = build_experiment(algo, env_id, {**overrides, **sampled}, env_kwargs, hyperparams_folder)
            experiment.n_timesteps = n_timesteps
            trial.set_user_attr("block", _jsonable(experiment.hyperparams))
            env = _trial_env(experiment, trial_seed)
            model = cls(
                experiment.policy,
                env,
                seed=trial_seed,
                device=device,
                verbose=1 if verbose >= 2 else 0,
                **experiment.algo_kwargs,
            )
            callback = TrialEvalCallback(trial, experiment, n_timesteps, n_evaluations, eval_episodes, verbose=verbose >= 2)
            model.learn(n_timesteps, callback=callback)
            if not callback.is_pruned and callback.done < n_evaluations:
                callback.evaluate()  # a learn() that stopped short of the last due point
        except (ValueError, AssertionError) as err:
            # A combination the algorithm refuses (rl-zoo does the same): a pruned trial, not a crashed study.
            trial.set_user_attr("error", _first_line(err))
            raise optuna.TrialPruned(_first_line(err)) from None
        finally:
            if env is not None:
                env.close()
        trial.set_user_attr("timesteps", int(model.num_timesteps))
        if callback.last_stats is not None:
            trial.set_user_attr("success_rate", callback.last_stats.success_rate)
            trial.set_user_attr("team_reward", float(callback.last_stats.team_reward.mean()))
        if callback.is_pruned:
            raise optuna.TrialPruned(f"pruned at evaluation {callback.done}/{n_evaluations}")
        return callback.last_value

    return objective


def summarise_study(study: optuna.Study, log_folder: str | Path, verbose: int = 1) -> Path:
    """Write ``trials.csv`` and ``best.yml`` of a study into ``<log_folder>/<algo>/optuna/<study>/`` and print
    its best trial, from the setting the study keeps: what a driver does once its workers have ended."""
    setting = study.user_attrs["setting"]
    folder = Path(log_folder) / setting["algo"] / "optuna" / study.study_name
    _summarise(study, setting["algo"], setting["env_id"], int(setting["n_timesteps"]), folder, verbose)
    return folder


def _summarise(study: optuna.Study, algo: str, env_id: str, n_timesteps: int, folder: Path, verbose: int) -> None:
    """Write trials.csv and best.yml into the study's folder and print the best trial and its block."""
    write_trials_csv(study, folder / "trials.csv")
    block = best_block(study, algo, env_id, n_timesteps)
    if block is None:
        if verbose:
            print(f"study {study.study_name!r}: no trial completed yet ({len(study.trials)} in all)", flush=True)
        return
    with atomic_file(folder / "best.yml", mode="w") as file:
        file.write(block)
    if verbose:
        best = study.best_trial
        print(f"\nstudy {study.study_name!r}: {len(study.trials)} trials; best is trial {best.number}, value {best.value:.4f}")
        print(f"best parameters: {best.params}")
        print(f"as a zoo/hyperparams/{algo}.yml block (written to {folder / 'best.yml'}):\n")
        print(block, flush=True)

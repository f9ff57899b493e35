"""Finding a trained model (shipped, or in a run folder) and loading it for a scenario, possibly through an
observation view (``sb3_roundup.env.views``), with clear errors. Every model the package reads goes through
:func:`load_saved`, which reads it as data (:mod:`sb3_roundup.zoo.safe_load`): a file from someone else runs
no code."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecEnv

from sb3_roundup.env.config import RoundupConfig, make_config
from sb3_roundup.env.observation import ObservationLayout
from sb3_roundup.env.views import ReductionView, parse_view
from sb3_roundup.evaluation import JointPolicy, model_policy, viewed_policy
from sb3_roundup.zoo.algos import algo_class
from sb3_roundup.zoo.paths import shipped_model_path
from sb3_roundup.zoo.runs import run_folders
from sb3_roundup.zoo.safe_load import ModelFileError, load_model_file


def find_model(
    algo: str,
    env_id: str,
    folder: str | Path | None = None,
    exp_id: int = 0,
    load_best: bool = False,
    load_checkpoint: int | None = None,
) -> Path:
    """The model file to play or evaluate, as rl-zoo's ``enjoy`` picks it.

    :param folder: a log folder (``-f`` of ``train``); ``None`` means the shipped model.
    :param exp_id: the run number N of ``<env>_<N>``; 0 means the newest run.
    :param load_best: the run's ``best_model.zip`` instead of its final model.
    :param load_checkpoint: the run's checkpoint at this many agent-steps.
    """
    if folder is None:
        if load_best or load_checkpoint is not None or exp_id:
            raise ValueError(
                "--exp-id, --load-best and --load-checkpoint pick a trained run: give its log folder with --folder"
            )
        return shipped_model_path(algo, env_id)
    runs = run_folders(folder, algo, env_id)
    if not runs:
        raise ValueError(f"no run of {algo} on {env_id} in {Path(folder) / algo}")
    if exp_id and exp_id not in runs:
        raise ValueError(f"--exp-id {exp_id}: no run {env_id}_{exp_id}; the runs are {sorted(runs)}")
    run = runs[exp_id or max(runs)]
    if load_checkpoint is not None:
        path = run / "checkpoints" / f"rl_model_{load_checkpoint}_steps.zip"
        if not path.exists():
            steps = sorted(int(p.name.split("_")[2]) for p in (run / "checkpoints").glob("rl_model_*_steps.zip"))
            raise ValueError(f"--load-checkpoint {load_checkpoint}: {run} has checkpoints at {steps}")
        return path
    path = run / ("best_model.zip" if load_best else f"{env_id}.zip")
    if not path.exists():
        what = "best model (no evaluation yet)" if load_best else "final model (the run has not finished)"
        raise ValueError(f"{path} does not exist: {run} has no {what}; --load-checkpoint STEP plays a checkpoint")
    return path


def load_saved(
    cls: type[BaseAlgorithm],
    path: Path,
    what: str,
    env: VecEnv | None = None,
    device: str = "cpu",
    hyperparams: dict[str, Any] | None = None,
    **overrides: Any,
) -> BaseAlgorithm:
    """Load ``path`` as a ``cls`` model as data (:func:`~sb3_roundup.zoo.safe_load.load_model_file`: nothing
    in the file is unpickled), with ``overrides`` laid over its saved arguments, and one clear error
    (naming ``what``, e.g. "model") for a missing file, one the safe loader will not read, or one that
    is not a ``cls`` model; with an env, a ``ValueError`` (the env does not fit the model, which the
    load says itself) passes as it is. ``hyperparams``: the run's, for a model that continues training."""
    if not path.exists():
        raise ValueError(f"{what} {path} does not exist")
    try:
        return load_model_file(cls, path, env=env, device=device, hyperparams=hyperparams, what=what, **overrides)
    except ModelFileError:
        raise
    except ValueError as err:
        if env is not None:
            raise
        failure: Exception = err
    except Exception as err:  # noqa: BLE001 - a corrupt zip surfaces as many exception types
        failure = err
    raise ValueError(f"{what} {path} cannot be loaded as {cls.__name__}: {type(failure).__name__}: {failure}") from None


def load_for_scenario(
    algo: str,
    path: str | Path,
    env_id: str,
    env_kwargs: dict[str, Any] | None = None,
    view: str | dict[str, Any] | ReductionView | None = None,
) -> BaseAlgorithm:
    """Load ``path`` as ``algo`` and check it fits ``env_id``'s observations, or with ``view`` the
    observations that view shows of ``env_id`` (a roundup-4v1 model playing roundup-6v2 through ``as-4v1``).

    :raises ValueError: for a missing or unreadable file, a view that cannot show the preset, or a model
        trained on another scenario or observation layout (naming both).
    """
    path = Path(path)
    model = load_saved(algo_class(algo), path, "model")
    cfg = make_config(env_id, **(env_kwargs or {}))
    shown = parse_view(view)
    layout = ObservationLayout.of(cfg) if shown is None else shown.bind(cfg).layout
    seen = env_id if shown is None else f"{env_id} through the view {shown.describe()}"
    trained = getattr(model, "obs_layout", None)
    if trained is not None and trained != layout:
        raise ValueError(
            f"{path} was trained with observation layout {trained.describe()} per UAV; {seen} has {layout.describe()}. "
            "A model plays the layout it trained on; a roundup-4v1 model plays the two-target presets through --view as-4v1"
        )
    if model.observation_space.shape != (layout.size,):
        raise ValueError(
            f"{path} was trained on observations of shape {model.observation_space.shape}; {seen} has ({layout.size},)"
        )
    return model


def play_policy(
    model: BaseAlgorithm, config: RoundupConfig, view: str | dict[str, Any] | ReductionView | None = None
) -> JointPolicy:
    """``model`` as a joint policy on ``config``'s arenas: each UAV acts on its own observation, shown
    through ``view`` first when one is given."""
    shown = parse_view(view)
    return viewed_policy(model_policy(model), None if shown is None else shown.bind(config))

"""The run store: what a run folder says about itself, and the key that identifies a run.

A run is identified by its **key**: the first 16 hex digits of the sha256 of its fully resolved
configuration (:func:`resolved_config`): the algorithm, env, seed and agent-steps, the merged
hyperparameter block as ``<env>/config.yml`` holds it (``policy_kwargs`` evaluated, numbers as
floats, ``env_kwargs`` and ``view`` apart), and what the run started from (``--init-actor`` or
``--trained-agent``: the source run's key and the model's path inside it, or the file's content
digest for a model outside any run folder). ``train`` writes the key and the configuration it
hashes into ``<env>/key.yml``; a run from before the key has it computed from its ``args.yml`` and
``config.yml`` the same way, so old and new runs of one configuration share a key. Whether a run
of a configuration exists is then a look-up in a :class:`RunIndex` (one scan of
``<log_folder>/<algo>/<env>_*``).

A run is *finished* once ``sessions.yml`` says it trained its ``n_timesteps`` (a run from before
that file counts as finished when it kept its model or a score); one that stopped early is resumed
in place (``sb3-roundup train --resume FOLDER``), never started again.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from pathlib import Path
from typing import Any

import yaml

from sb3_roundup.atomic import atomic_file
from sb3_roundup.env.views import parse_view, view_name
from sb3_roundup.zoo.hyperparams import block_view, policy_kwargs_value

#: ``<run>/<env>/key.yml``: the run's key and the configuration it is the hash of.
KEY_FILE = "key.yml"
#: The block keys that the key holds as fields of their own (or, for ``n_timesteps``, as resolved).
_APART = ("n_timesteps", "env_kwargs", "view")
#: How a key names a run's newest checkpoint once the run has finished (what a later stage continues).
LAST_CHECKPOINT = "checkpoints/last"
_CHECKPOINT = re.compile(r"checkpoints/rl_model_(\d+)_steps\.zip")


def run_folders(log_folder: str | Path, algo: str, env_id: str) -> dict[int, Path]:
    """The numbered runs ``<log_folder>/<algo>/<env>_<N>`` by N."""
    runs = {}
    for path in (Path(log_folder) / algo).glob(f"{env_id}_*"):
        suffix = path.name[len(env_id) + 1 :]
        if suffix.isdigit() and path.is_dir():
            runs[int(suffix)] = path
    return runs


def read_yaml(path: Path) -> Any:
    return yaml.safe_load(path.read_text()) if path.exists() else None


def run_args(run: Path) -> dict[str, Any]:
    """A run folder's ``<env>/args.yml``; a folder without exactly one is a ``ValueError``."""
    files = list(Path(run).glob("*/args.yml"))
    if len(files) != 1:
        raise ValueError(f"{run} is not a run folder (no <env>/args.yml inside)")
    return yaml.safe_load(files[0].read_text())


def read_sessions(sessions_file: Path) -> list[dict[str, Any]]:
    """The entries of a run's ``sessions.yml`` (none for a run from before the file existed)."""
    return read_yaml(sessions_file) or []


def run_start(sessions_file: Path) -> int:
    """The agent-steps a run's model had when the run began (``sessions.yml``'s first session): 0, or
    the steps of the model a ``--trained-agent`` run continued."""
    sessions = read_sessions(sessions_file)
    return int(sessions[0]["steps_from"]) if sessions else 0


def trained_steps(run: Path, env_id: str) -> tuple[int, int] | None:
    """``(trained, target)`` agent-steps of the run by its ``sessions.yml`` (``None`` without one)."""
    sessions = read_sessions(run / env_id / "sessions.yml")
    if not sessions:
        return None
    args = read_yaml(run / env_id / "args.yml")
    return int(sessions[-1]["steps_to"]), int(sessions[0]["steps_from"]) + int(args["n_timesteps"])


def is_finished(run: Path, env_id: str) -> bool:
    """Whether the run trained all its agent-steps (:mod:`module docstring <sb3_roundup.zoo.runs>`)."""
    steps = trained_steps(run, env_id)
    if steps is not None:
        return steps[0] >= steps[1]
    return (run / f"{env_id}.zip").exists() or (run / "heldout.json").exists() or (run / "scores").is_dir()


def canonical(value: Any) -> Any:
    """``value`` in the one form the key hashes: numbers as floats, mappings with string keys, classes by name."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, float)):
        return float(value) if math.isfinite(value) else repr(float(value))
    if isinstance(value, (list, tuple)):
        return [canonical(v) for v in value]
    if isinstance(value, dict):
        return {str(k): canonical(v) for k, v in value.items()}
    if isinstance(value, type) or callable(value):
        return f"{getattr(value, '__module__', '')}.{getattr(value, '__qualname__', repr(value))}"
    return repr(value)


def resolved_config(
    algo: str, env_id: str, seed: int, n_timesteps: int, block: dict[str, Any], start: dict[str, Any] | None = None
) -> dict[str, Any]:
    """The configuration a run key hashes (module docstring); ``block`` is the merged hyperparameter
    block (``Experiment.hyperparams``, what ``config.yml`` holds); ``start`` is :func:`start_reference`'s."""
    hyperparams = {k: v for k, v in block.items() if k not in _APART}
    if "policy_kwargs" in hyperparams:
        hyperparams["policy_kwargs"] = policy_kwargs_value(hyperparams["policy_kwargs"])
    return {
        "algo": algo,
        "env": env_id,
        "seed": int(seed),
        "n_timesteps": int(n_timesteps),
        "hyperparams": canonical(hyperparams),
        "env_kwargs": canonical(dict(block.get("env_kwargs") or {})),
        "view": canonical(view_name(block_view(block.get("view")))),
        "start": start,
    }


def run_key(config: dict[str, Any]) -> str:
    """The key of a :func:`resolved_config`: 16 hex digits of the sha256 of its canonical JSON."""
    text = json.dumps(canonical(config), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def file_digest(path: Path) -> str:
    """The sha256 of a file's content (a model's identity, whatever its name or time)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def run_folder_of(path: Path) -> Path | None:
    """The run folder holding the file ``path`` (its final model, an averaged model, a checkpoint), if any."""
    for folder in list(path.parents)[:3]:
        if folder.is_dir() and len(list(folder.glob("*/args.yml"))) == 1:
            return folder
    return None


def locate(model: str, recorded_log_folder: str | None, log_folder: Path | None) -> Path:
    """A model path as a run's ``args.yml`` wrote it, found again: relative to the log folder the run
    now lies in when it was written under the log folder the run was started with, else as written."""
    path = Path(model)
    if path.is_absolute() or recorded_log_folder is None or log_folder is None:
        return path
    try:
        moved = log_folder / path.relative_to(recorded_log_folder)
    except ValueError:
        return path
    return moved if moved.parent.exists() or not path.parent.exists() else path


def start_reference(
    how: str, model: str | None, recorded_log_folder: str | None = None, log_folder: Path | None = None
) -> dict[str, Any] | None:
    """What a run started from, for its key: ``None``, or ``{how: {"run": KEY, "model": PATH_IN_RUN}}``
    for a model of a run folder (its checkpoint at the step the run ended: :data:`LAST_CHECKPOINT`),
    ``{how: {"sha256": DIGEST}}`` for another file (``how``: ``init_actor`` or ``trained_agent``)."""
    if model is None:
        return None
    path = locate(model, recorded_log_folder, log_folder)
    source = run_folder_of(path)
    if source is not None:
        inside = path.relative_to(source).as_posix()
        checkpoint = _CHECKPOINT.fullmatch(inside)
        if checkpoint is not None:
            steps = trained_steps(source, run_args(source)["env"])
            if steps is not None and int(checkpoint.group(1)) == steps[0]:
                inside = LAST_CHECKPOINT
        return {how: {"run": key_of_run(source), "model": inside}}
    if path.is_file():
        return {how: {"sha256": file_digest(path)}}
    return {how: {"missing": str(model)}}


def key_of_run(run: Path) -> str:
    """A run folder's key: its ``key.yml``'s, or for a run from before the key, computed from its
    ``args.yml`` and ``config.yml`` (module docstring)."""
    args = run_args(run)
    stored = read_yaml(run / args["env"] / KEY_FILE)
    if stored is not None:
        return stored["run_key"]
    return run_key(config_of_run(run, args))


def config_of_run(run: Path, args: dict[str, Any]) -> dict[str, Any]:
    """The :func:`resolved_config` of a run folder from its ``args.yml`` (``args``) and ``config.yml``."""
    block = read_yaml(run / args["env"] / "config.yml") or {}
    log_folder = run.parent.parent
    start = None
    for how in ("init_actor", "trained_agent"):
        start = start or start_reference(how, args.get(how), args.get("log_folder"), log_folder)
    return resolved_config(args["algo"], args["env"], args["seed"], args["n_timesteps"], block, start)


def write_key(folder: Path, env_id: str, config: dict[str, Any]) -> str:
    """Write ``<folder>/<env>/key.yml`` (the key and the configuration it hashes); return the key."""
    key = run_key(config)
    with atomic_file(folder / env_id / KEY_FILE, mode="w") as file:
        yaml.safe_dump({"run_key": key, "config": canonical(config)}, file, sort_keys=False)
    return key


class RunIndex:
    """The runs of a log folder by key, scanned once per ``(algo, env)``: the look-up behind "is this
    run done?". Folders that are not readable runs (no ``args.yml``, a half-written start) are left out."""

    def __init__(self, log_folder: str | Path) -> None:
        self.log_folder = Path(log_folder)
        self._groups: dict[tuple[str, str], dict[str, list[Path]]] = {}

    def runs(self, algo: str, env_id: str, key: str) -> list[Path]:
        """The run folders of ``key`` (by run number), finished or not."""
        group = self._groups.get((algo, env_id))
        if group is None:
            group = self._groups[algo, env_id] = {}
            for _, run in sorted(run_folders(self.log_folder, algo, env_id).items()):
                try:
                    group.setdefault(key_of_run(run), []).append(run)
                except (ValueError, KeyError, TypeError, OSError, yaml.YAMLError):
                    continue
        return list(group.get(key, []))

    def add(self, run: Path, algo: str, env_id: str, key: str) -> None:
        """Record a run this process has just trained."""
        if (algo, env_id) in self._groups:
            self._groups[algo, env_id].setdefault(key, []).append(run)


def view_field(view: Any) -> Any:
    """A view as records write it (its name in ``VIEWS``, or its fields), from any form ``parse_view`` reads."""
    return view_name(parse_view(view))

"""Loading a model zip as data: nothing in the file is unpickled, so a file from someone else runs no code.

An SB3 model zip holds its weights (``*.pth``, which SB3 reads with ``torch.load(weights_only=True)``)
and a JSON ``data`` file whose fields that JSON cannot hold (``policy_class``, ``lr_schedule``,
``observation_space``, ``action_noise``, GCMSA's ``obs_layout``, ...) are cloudpickles. SB3's ``load``
unpickles every one of them, and a pickle can run any code. :func:`load_model_file` reads the JSON
itself and gives SB3's ``load`` every pickled field through ``custom_objects`` (SB3's documented way to
keep a field from being deserialized), rebuilt from plain data:

* the class is the algorithm's (the registry's, ``sb3_roundup.zoo.algos``); the policy class one of its
  ``policy_aliases``, picked by the module and name the pickle *names* (its opcodes are read with
  :mod:`pickletools`, which parses and never runs them);
* the observation layout (GCMSA, MADDPG) from the block counts in the JSON's readable copy of it,
  rebuilt with ``ObservationLayout.build`` and checked against that copy field for field; the spaces
  from the layout (or the plain shape) with ``sb3_roundup.env.spaces``;
* schedules as constants where the pickle is a constant (its number read from the opcodes), else the
  run's hyperparameters (``hyperparams``), else the learning rate the optimizer state holds;
  ``train_freq`` from its opcodes (a number and ``step`` / ``episode``); exploration noise from its
  readable copy (Gaussian), else the hyperparameters, else none;
* ``policy_kwargs`` from their readable copy: numbers, lists, dicts as they are, the layout rebuilt,
  activation and optimizer classes by their name in :data:`sb3_roundup.zoo.literals.ALLOWED_NAMES`.

A field the loader does not know how to rebuild, a policy class that is not the algorithm's, or a
layout it cannot read is a one-line :class:`ModelFileError` that says which. Plain ``GCMSA.load`` /
SB3's ``load`` still read the same files, pickles included, for files you trust.
"""

from __future__ import annotations

import base64
import binascii
import inspect
import io
import json
import pickletools
import re
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.type_aliases import TrainFreq, TrainFrequencyUnit
from stable_baselines3.common.utils import FloatSchedule
from stable_baselines3.common.vec_env import VecEnv

from sb3_roundup.algorithms.base import CentralisedOffPolicyAlgorithm
from sb3_roundup.algorithms.joint_buffer import JointReplayBuffer
from sb3_roundup.env.observation import ObservationLayout
from sb3_roundup.env.spaces import action_space, observation_space
from sb3_roundup.zoo.literals import CLASSES_BY_REPR

#: Pickled fields that only describe a session in progress: left empty (a loaded model starts a fresh rollout).
SESSION_FIELDS = ("_last_obs", "_last_episode_starts", "_last_original_obs", "ep_info_buffer", "ep_success_buffer", "env")
#: Schedules that SB3 keeps as callables (PPO's clip ranges besides the learning rate).
SCHEDULE_FIELDS = ("learning_rate", "clip_range", "clip_range_vf")
#: ``policy_kwargs`` entries that hold a class: read only by name, from the allow-list.
CLASS_KWARGS = ("activation_fn", "optimizer_class", "features_extractor_class", "share_features_extractor_class")
_LAYOUT_BLOCKS = ("own", "walls", "targets", "teammates", "obstacles")
_SB3_UTILS = "stable_baselines3.common.utils"
_TYPE_ALIASES = "stable_baselines3.common.type_aliases"
#: Pickle opcodes :func:`pickle_contents` follows; a pickle with any other opcode is not read.
_OPCODES = {
    "PROTO", "FRAME", "STOP", "MEMOIZE", "BINGET", "LONG_BINGET",
    "SHORT_BINUNICODE", "BINUNICODE", "UNICODE", "STACK_GLOBAL", "GLOBAL", "BININT", "BININT1", "BININT2",
    "BINFLOAT", "NONE", "NEWTRUE", "NEWFALSE", "EMPTY_TUPLE", "TUPLE1", "TUPLE2", "TUPLE3", "EMPTY_DICT",
    "SETITEM", "BUILD", "REDUCE", "NEWOBJ", "MARK", "TUPLE",
}  # fmt: skip


class ModelFileError(ValueError):
    """A model file the safe loader will not read, and why (one line, naming the file)."""


def load_model_file(
    cls: type[BaseAlgorithm],
    path: str | Path,
    env: VecEnv | None = None,
    device: str = "cpu",
    hyperparams: dict[str, Any] | None = None,
    what: str = "model",
    **overrides: Any,
) -> BaseAlgorithm:
    """``cls.load(path, env, device, **overrides)`` with every pickled field of the zip rebuilt from plain
    data (module docstring), so that loading runs no code from the file.

    :param hyperparams: the run's algorithm arguments (``Experiment.algo_kwargs``), for the fields a
        file holds only as code (a learning-rate schedule, exploration noise other than Gaussian);
        ``None`` when only playing the model.
    :param what: what the file is, for messages ("model", "checkpoint", "--init-actor").
    :raises ModelFileError: for a file the loader cannot read as data (naming the field and why).
    """
    path = Path(path)
    raw = path.read_bytes()
    try:
        with zipfile.ZipFile(io.BytesIO(raw)) as archive:
            data = json.loads(archive.read("data")) if "data" in archive.namelist() else None
            optimizer_lr = _optimizer_lr(archive)
    except (zipfile.BadZipFile, json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ModelFileError(f"{what} {path} cannot be loaded as {cls.__name__}: not an SB3 model zip ({err})") from None
    if not isinstance(data, dict):
        raise ModelFileError(f"{what} {path} cannot be loaded as {cls.__name__}: not an SB3 model zip (no data)")
    custom = rebuilt_fields(cls, data, hyperparams or {}, optimizer_lr, f"{what} {path}")
    return cls.load(_NamedBytes(raw, str(path)), env=env, device=device, custom_objects=custom, **overrides)


class _NamedBytes(io.BytesIO):
    """The file's bytes, read once (what was checked is what is loaded), with its name for messages."""

    def __init__(self, raw: bytes, name: str) -> None:
        super().__init__(raw)
        self.name = name


def rebuilt_fields(
    cls: type[BaseAlgorithm], data: dict[str, Any], hyperparams: dict[str, Any], optimizer_lr: float | None, name: str
) -> dict[str, Any]:
    """``custom_objects`` for SB3's ``load``: every field of ``data`` that is pickled, rebuilt from plain
    data, and the spaces and policy class in every case (``name``: the file, for messages)."""

    def refuse(why: str) -> ModelFileError:
        return ModelFileError(f"{name} cannot be loaded as data: {why}")

    layout = stated_layout(data, refuse) if issubclass(cls, CentralisedOffPolicyAlgorithm) else None
    custom: dict[str, Any] = dict.fromkeys(SESSION_FIELDS)
    custom["policy_class"] = policy_class(cls, data.get("policy_class"), refuse)
    custom["observation_space"] = _observation_space(data.get("observation_space"), layout, refuse)
    custom["action_space"] = _action_space(data.get("action_space"), refuse)
    custom["replay_buffer_class"] = JointReplayBuffer if layout is not None else None
    if layout is not None:
        custom["obs_layout"] = layout
        n_agents, shown = data.get("n_agents"), layout.teammates.count + 1
        # Through a view an arena has more agents than the layout shows UAVs, never fewer.
        if isinstance(n_agents, bool) or not isinstance(n_agents, int) or n_agents < shown:
            raise refuse(f"n_agents={n_agents!r} does not fit its observation layout of {shown} UAVs")
    for key, entry in data.items():
        if key in custom or not _pickled(entry):
            continue
        if key == "policy_kwargs":
            custom[key] = _policy_kwargs(entry, layout, refuse)
        elif key in SCHEDULE_FIELDS:
            custom[key] = _schedule_value(cls, key, entry, hyperparams, optimizer_lr, refuse)
        elif key == "lr_schedule":
            continue  # rebuilt below from the learning rate
        elif key == "train_freq":
            custom[key] = _train_freq(entry, refuse)
        elif key == "action_noise":
            custom[key] = _action_noise(entry, hyperparams)
        elif key in ("rollout_buffer_class",):
            custom[key] = None  # the algorithm's default
        else:
            raise refuse(f"its field {key!r} is a pickled {entry.get(':type:', 'object')} that the safe loader does not read")
    rate = custom.get("learning_rate", data.get("learning_rate"))
    if "lr_schedule" in data:
        custom["lr_schedule"] = FloatSchedule(rate if callable(rate) or isinstance(rate, (int, float)) else 0.0)
    return custom


def _pickled(entry: Any) -> bool:
    """Whether a field of ``data`` is one SB3's ``load`` would unpickle (its own test, in ``json_to_data``)."""
    return isinstance(entry, dict) and ":serialized:" in entry


def pickle_contents(entry: dict[str, Any]) -> tuple[list[tuple[str, str]], list[Any]] | None:
    """The globals a pickled field names (``(module, name)``) and the numbers and strings it holds, in
    order, read from its opcodes with :func:`pickletools.genops` (parsing only: nothing is imported or
    run). ``None`` for a pickle with opcodes outside the few that plain references and constants use."""
    try:
        raw = base64.b64decode(str(entry[":serialized:"]).encode(), validate=True)
        ops = list(pickletools.genops(raw))
    except (binascii.Error, ValueError, TypeError):
        return None
    names: list[tuple[str, str]] = []
    literals: list[Any] = []
    stack: list[Any] = []
    memo: list[Any] = []
    for op, arg, _ in ops:
        if op.name not in _OPCODES:
            return None
        if op.name in ("SHORT_BINUNICODE", "BINUNICODE", "UNICODE", "BININT", "BININT1", "BININT2", "BINFLOAT"):
            stack.append(arg)
        elif op.name == "MEMOIZE":
            memo.append(stack[-1] if stack else None)
        elif op.name in ("BINGET", "LONG_BINGET"):
            stack.append(memo[arg] if isinstance(arg, int) and arg < len(memo) else None)
        elif op.name == "STACK_GLOBAL":
            if len(stack) < 2 or not all(isinstance(s, str) for s in stack[-2:]):
                return None
            module, qualname = stack.pop(-2), stack.pop()
            names.append((module, qualname))
            stack.append(("global", module, qualname))
        elif op.name == "GLOBAL":
            module, _, qualname = str(arg).partition(" ")
            names.append((module, qualname))
            stack.append(("global", module, qualname))
        else:
            stack.append(None)
    literals = [item for item in stack if isinstance(item, (str, int, float)) and not isinstance(item, bool)]
    return names, literals


def policy_class(cls: type[BaseAlgorithm], entry: Any, refuse: Any) -> type:
    """The policy class a file names, if it is one of ``cls.policy_aliases`` (a plain alias name, or a
    pickle that only names the class)."""
    known = {(c.__module__, c.__qualname__): c for c in cls.policy_aliases.values()}
    allowed = sorted({f"{m}.{n}" for m, n in known})
    if isinstance(entry, str) and entry in cls.policy_aliases:
        return cls.policy_aliases[entry]
    contents = pickle_contents(entry) if _pickled(entry) else None
    if contents is not None:
        names, literals = contents
        if len(names) == 1 and not literals and names[0] in known:
            return known[names[0]]
        if len(names) == 1 and not literals:
            raise refuse(f"its policy class {'.'.join(names[0])} is not one of {cls.__name__}'s {allowed}")
    raise refuse(f"its policy_class is not a plain reference to one of {cls.__name__}'s policies {allowed}")


def stated_layout(data: dict[str, Any], refuse: Any) -> ObservationLayout:
    """The observation layout a GCMSA / MADDPG file was trained on, rebuilt from the block counts of
    its readable copy and checked against that copy, block by block."""
    entry = data.get("obs_layout")
    if not isinstance(entry, dict) or not all(isinstance(entry.get(block), str) for block in _LAYOUT_BLOCKS):
        raise refuse("it holds no readable observation layout (obs_layout)")
    counts = {}
    for block in _LAYOUT_BLOCKS:
        found = re.search(r"\bcount=(\d+)", entry[block])
        if found is None:
            raise refuse(f"its observation layout's {block} block {entry[block][:80]!r} cannot be read")
        counts[block] = int(found.group(1))
    if counts["teammates"] < 1 or counts["own"] != 1 or counts["walls"] != 1:
        raise refuse(f"its observation layout has blocks {counts}, not a roundup layout")
    search = entry.get("search") is not None  # (absent from files saved before the searched-ground block)
    layout = ObservationLayout.build(counts["teammates"] + 1, counts["targets"], counts["obstacles"], search)
    blocks = (*_LAYOUT_BLOCKS, "search") if search else _LAYOUT_BLOCKS
    differing = [block for block in blocks if repr(getattr(layout, block)) != entry[block]]
    if differing:
        raise refuse(f"its observation layout's blocks {differing} are not those of this release's layouts")
    return layout


def _observation_space(entry: Any, layout: ObservationLayout | None, refuse: Any) -> spaces.Box:
    """One agent's observation space: the layout's, or for SB3's algorithms a Box of the file's plain shape."""
    shape = entry.get("_shape") if isinstance(entry, dict) else None
    if not (isinstance(shape, list) and len(shape) == 1 and isinstance(shape[0], int) and shape[0] > 0):
        raise refuse(f"its observation space has no readable flat shape (got {shape!r})")
    if entry.get("dtype") != "float32":
        raise refuse(f"its observation space has dtype {entry.get('dtype')!r}, not float32")
    if layout is not None and shape[0] != layout.size:
        raise refuse(f"its observation space of shape {tuple(shape)} does not fit its observation layout ({layout.size},)")
    return observation_space(layout) if layout is not None else spaces.Box(-1.0, 1.0, (shape[0],), np.float32)


def _action_space(entry: Any, refuse: Any) -> spaces.Box:
    shape = entry.get("_shape") if isinstance(entry, dict) else None
    if shape != [1]:
        raise refuse(f"its action space has shape {shape!r}; a roundup agent acts with one heading rate, shape [1]")
    return action_space()


def _policy_kwargs(entry: dict[str, Any], layout: ObservationLayout | None, refuse: Any) -> dict[str, Any]:
    """``policy_kwargs`` from their readable copy (module docstring)."""
    kwargs: dict[str, Any] = {}
    for key, value in entry.items():
        if key in (":type:", ":serialized:"):
            continue
        if key == "obs_layout":
            if layout is None:
                raise refuse("its policy_kwargs hold an observation layout, which its algorithm does not take")
            kwargs[key] = layout
        elif isinstance(value, str) and value in CLASSES_BY_REPR:
            kwargs[key] = CLASSES_BY_REPR[value]
        elif key in CLASS_KWARGS:
            raise refuse(f"its policy_kwargs {key}={value!r} is not one of the classes the safe loader reads by name")
        else:
            kwargs[key] = value
    return kwargs


def _schedule_value(
    cls: type[BaseAlgorithm], key: str, entry: dict[str, Any], hyperparams: dict[str, Any], optimizer_lr: float | None,
    refuse: Any,
) -> Any:  # fmt: skip
    """A pickled schedule: its constant (read from the opcodes), else the run's hyperparameter, else (the
    learning rate) the optimizer's last one, else the algorithm's default."""
    contents = pickle_contents(entry)
    if contents is not None:
        names, literals = contents
        numbers = [x for x in literals if isinstance(x, (int, float))]
        if names and set(names) <= {(_SB3_UTILS, "FloatSchedule"), (_SB3_UTILS, "ConstantSchedule")} and len(numbers) == 1:
            return float(numbers[0])
    if key in hyperparams:
        return hyperparams[key]
    if key == "learning_rate" and optimizer_lr is not None:
        return optimizer_lr
    default = inspect.signature(cls.__init__).parameters.get(key)
    if default is not None and default.default is not inspect.Parameter.empty:
        return default.default
    raise refuse(f"its {key} is a pickled schedule; give the run's hyperparameters to load it")


def _train_freq(entry: dict[str, Any], refuse: Any) -> TrainFreq:
    contents = pickle_contents(entry)
    expected = {(_TYPE_ALIASES, "TrainFreq"), (_TYPE_ALIASES, "TrainFrequencyUnit")}
    if contents is not None and set(contents[0]) == expected:
        numbers = [x for x in contents[1] if isinstance(x, int)]
        units = [x for x in contents[1] if x in ("step", "episode")]
        if len(numbers) == 1 and len(units) == 1:
            return TrainFreq(numbers[0], TrainFrequencyUnit(units[0]))
    raise refuse("its train_freq is not a plain (number, step or episode) pair")


def _action_noise(entry: dict[str, Any], hyperparams: dict[str, Any]) -> Any:
    """Gaussian noise from its readable copy (the ``mu`` and ``sigma`` SB3 writes beside the pickle), else
    the run's ``action_noise``, else none (GCMSA and MADDPG then build theirs from ``exploration_noise``)."""
    text = str(entry.get("_base_noise", "")) if "_base_noise" in entry else None
    mu, sigma = entry.get("_mu"), entry.get("_sigma")
    if text is not None:
        found = re.fullmatch(r"NormalActionNoise\(mu=\[([^\]]*)\], sigma=\[([^\]]*)\]\)", text)
        mu, sigma = (found.group(1), found.group(2)) if found else (None, None)
    elif "NormalActionNoise" not in str(entry.get(":type:")):
        mu = sigma = None
    try:
        if isinstance(mu, str) and isinstance(sigma, str):
            means = np.array(mu.strip("[] ").split(), dtype=np.float64)
            stds = np.array(sigma.strip("[] ").split(), dtype=np.float64)
            if means.shape == stds.shape == (1,):
                return NormalActionNoise(means, stds)
    except ValueError:
        pass
    return hyperparams.get("action_noise")


def _optimizer_lr(archive: zipfile.ZipFile) -> float | None:
    """The learning rate the saved optimizer state holds (its first param group), read with weights_only."""
    for name in ("actor.optimizer.pth", "policy.optimizer.pth"):
        if name in archive.namelist():
            try:
                with archive.open(name) as file:
                    state = th.load(file, map_location="cpu", weights_only=True)
                rate = state["param_groups"][0]["lr"]
            except Exception:  # noqa: BLE001 - then the file has no usable rate; loading reports the real fault
                return None
            return float(rate) if isinstance(rate, (int, float)) else None
    return None

"""ONNX export of the decentralised actor, for flying a trained policy without torch or SB3.

UAV engineers deploy the actor alone: at execution time each UAV maps its own observation to its
heading rate (decentralised execution), so the critics, target networks, replay buffer and the
rest of the SB3 model stay behind. :func:`export_onnx` writes that actor as an ONNX graph with
one input, ``observation`` ``(batch, obs_dim)`` float32 (the batch axis is dynamic, so a UAV runs
it on its single observation and a simulator on many), and one output, ``action`` ``(batch, 1)``:
the heading rate as a fraction of ``max_turn_rate``, in [-1, 1], exactly what
``model.predict(obs, deterministic=True)`` returns.

A graph alone does not say how to build its input, so the file's ``metadata_props`` carry the
observation layout (which columns hold the own state, the walls, each target, teammate and
obstacle, and their fields) and, when the scenario is known, the whole ``RoundupConfig`` (the
arena size that scales positions, ``max_turn_rate`` and ``dt`` that turn an action into a turn).
:func:`load_onnx_metadata` reads them back with the ``onnx`` package alone.

``onnx`` is an optional dependency (the ``onnx`` extra); it is imported only when a function
here needs it, so the rest of the package works without it.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import io
import json
import os
import warnings
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from sb3_contrib import TQC
from stable_baselines3 import DDPG, PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.distributions import StateDependentNoiseDistribution
from torch import nn

from sb3_roundup.algorithms import GCMSA, MADDPG, MAPPO
from sb3_roundup.atomic import atomic_path, with_suffix
from sb3_roundup.env.config import RoundupConfig, make_config
from sb3_roundup.env.observation import EntityBlock, ObservationLayout

#: What the ``action`` output means, written into every exported file.
ACTION_DESCRIPTION = "heading rate as a fraction of max_turn_rate, in [-1, 1]"
INPUT_NAME = "observation"
OUTPUT_NAME = "action"
#: The oldest opset every supported actor exports to (GCMSA's attention unflattens its heads: opset 13).
MIN_OPSET = 13

#: The algorithms whose actor can be exported, by the names the zoo and the command line use. A model
#: takes the name of the most derived class it is an instance of (DDPG subclasses TD3, MAPPO PPO).
SUPPORTED: dict[str, type[BaseAlgorithm]] = {
    "gcmsa": GCMSA,
    "maddpg": MADDPG,
    "ddpg": DDPG,
    "td3": TD3,
    "sac": SAC,
    "tqc": TQC,
    "ppo": PPO,
    "mappo": MAPPO,
}


# ------------------------------------------------------------------ actor wrappers
class CentralisedActor(nn.Module):
    """GCMSA's or MADDPG's parameter-shared actor: ``actor(obs, extras=False).actions``, already in [-1, 1].

    ``extras=False`` skips the goal cognition and attention entropy, which only training uses.
    """

    def __init__(self, actor: nn.Module) -> None:
        super().__init__()
        self.actor = actor

    def forward(self, observation: th.Tensor) -> th.Tensor:
        return self.actor(observation, extras=False).actions


class DeterministicActor(nn.Module):
    """TD3's or DDPG's actor, ``actor(obs)``: a deterministic policy whose tanh output is in [-1, 1]."""

    def __init__(self, actor: nn.Module) -> None:
        super().__init__()
        self.actor = actor

    def forward(self, observation: th.Tensor) -> th.Tensor:
        return self.actor(observation)


class SquashedGaussianActor(nn.Module):
    """SAC's or TQC's actor, deterministically: tanh of the Gaussian's mean.

    ``actor(obs, deterministic=True)`` goes through a distribution object; the mode of both its
    kinds (the squashed diagonal Gaussian and, with gSDE, the state-dependent noise distribution with
    its tanh bijector) is ``tanh(mean)``, so the graph is only the mean network and a tanh.
    """

    def __init__(self, actor: nn.Module) -> None:
        super().__init__()
        self.actor = actor

    def forward(self, observation: th.Tensor) -> th.Tensor:
        mean_actions, _, _ = self.actor.get_action_dist_params(observation)
        return th.tanh(mean_actions)


class ClippedMeanActor(nn.Module):
    """MAPPO's attention actor, deterministically: its Gaussian's mean clipped to [-1, 1], as ``predict``
    clips the unsquashed Gaussian's actions (the log std does not enter the deterministic action)."""

    def __init__(self, actor: nn.Module) -> None:
        super().__init__()
        self.actor = actor

    def forward(self, observation: th.Tensor) -> th.Tensor:
        return th.clamp(self.actor(observation), -1.0, 1.0)


class GaussianMeanActor(nn.Module):
    """PPO's policy, deterministically, as ``ActorCriticPolicy.predict`` computes it: the distribution's
    mode (its mean, or tanh of it under gSDE with ``squash_output``), clipped to the action space
    (SB3 clips rather than squashes an unsquashed Gaussian's actions)."""

    def __init__(self, policy: nn.Module, low: np.ndarray, high: np.ndarray) -> None:
        super().__init__()
        self.policy = policy
        dist = policy.action_dist
        self.squash = isinstance(dist, StateDependentNoiseDistribution) and dist.bijector is not None
        self.clip = not policy.squash_output
        self.register_buffer("low", th.as_tensor(low, dtype=th.float32), persistent=False)
        self.register_buffer("high", th.as_tensor(high, dtype=th.float32), persistent=False)

    def forward(self, observation: th.Tensor) -> th.Tensor:
        features = self.policy.extract_features(observation, self.policy.pi_features_extractor)
        mean_actions = self.policy.action_net(self.policy.mlp_extractor.forward_actor(features))
        if self.squash:
            mean_actions = th.tanh(mean_actions)
        return th.clamp(mean_actions, self.low, self.high) if self.clip else mean_actions


def algorithm_name(model: BaseAlgorithm) -> str:
    """The zoo's name of ``model``'s algorithm (``"gcmsa"``, ``"td3"``, ...).

    :raises ValueError: if its actor cannot be exported, listing the algorithms that can.
    """
    matches = [(name, cls) for name, cls in SUPPORTED.items() if isinstance(model, cls)]
    if matches:
        return max(matches, key=lambda match: len(match[1].__mro__))[0]  # the most derived class
    raise ValueError(
        f"model of type {type(model).__name__} is not supported for ONNX export; "
        f"supported: {', '.join(cls.__name__ for cls in SUPPORTED.values())}"
    )


def actor_module(model: BaseAlgorithm) -> nn.Module:
    """The module mapping observations ``(batch, obs_dim)`` to deterministic actions ``(batch, act_dim)``.

    It shares its parameters with ``model`` (nothing is copied).
    """
    name = algorithm_name(model)
    if name in ("gcmsa", "maddpg"):
        return CentralisedActor(model.actor)
    if name in ("ddpg", "td3"):
        return DeterministicActor(model.actor)
    if name in ("sac", "tqc"):
        return SquashedGaussianActor(model.actor)
    if name == "mappo":
        return ClippedMeanActor(model.actor)
    return GaussianMeanActor(model.policy, model.action_space.low, model.action_space.high)


# ------------------------------------------------------------------ layout and metadata
def layout_to_dict(layout: ObservationLayout) -> dict[str, dict[str, Any]]:
    """The layout as plain JSON data: for each block in order, its name, start column, token count and fields."""
    return {
        block.name: {"name": block.name, "start": block.start, "count": block.count, "fields": list(block.fields)}
        for block in layout.blocks
    }


def layout_from_dict(data: Mapping[str, Mapping[str, Any]]) -> ObservationLayout:
    """The :class:`ObservationLayout` written by :func:`layout_to_dict` (e.g. from a file's metadata); the
    searched-ground block is there only where the layout has it."""
    names = [f.name for f in dataclasses.fields(ObservationLayout)]
    required = [name for name in names if name != "search"]
    if not set(required) <= set(data) <= set(names):
        raise ValueError(f"observation layout has blocks {sorted(data)}; expected {required} (and optionally 'search')")
    return ObservationLayout(
        **{
            name: EntityBlock(
                str(data[name]["name"]), int(data[name]["start"]), int(data[name]["count"]), tuple(data[name]["fields"])
            )
            for name in names
            if name in data
        }
    )


def _scenario_config(scenario: str | RoundupConfig | None, env_kwargs: Mapping[str, Any] | None) -> RoundupConfig | None:
    if scenario is None:
        if env_kwargs:
            raise ValueError(f"env_kwargs={dict(env_kwargs)!r} were given without a scenario to apply them to")
        return None
    return make_config(scenario, **dict(env_kwargs or {}))


def _model_layout(model: BaseAlgorithm, name: str, config: RoundupConfig | None, scenario: Any) -> ObservationLayout:
    """The observation layout the model's actor reads, checked against the scenario where there is one."""
    space = model.observation_space
    if not isinstance(space, spaces.Box) or len(space.shape) != 1:
        raise ValueError(f"observation space {space} is not supported: ONNX export needs a flat Box (one UAV's vector)")
    described = f"scenario={scenario!r}"
    expected = None if config is None else ObservationLayout.of(config)
    if name in ("gcmsa", "maddpg", "mappo"):
        layout = model.obs_layout
        if config is not None and expected != layout:
            raise ValueError(
                f"{described} gives observations of {expected.size} values ({config.n_uavs} UAVs: "
                f"{expected.describe()}), but the model was trained on {layout.size} ({layout.teammates.count + 1} "
                f"UAVs: {layout.describe()}): pass the scenario (and env_kwargs) it was trained on"
            )
        return layout
    if config is None or expected is None:
        raise ValueError(
            f"scenario=None is invalid for a {type(model).__name__} model: SB3 models do not record the observation "
            "layout, so pass the scenario (and env_kwargs) they were trained on, e.g. scenario='roundup-3v1'"
        )
    if space.shape[0] != expected.size:
        raise ValueError(
            f"{described} gives observations of {expected.size} values, but the model's observation space has "
            f"{space.shape[0]}: pass the scenario (and env_kwargs) it was trained on"
        )
    return expected


def _check_action_space(model: BaseAlgorithm) -> None:
    space = model.action_space
    if not (isinstance(space, spaces.Box) and np.all(space.low == -1.0) and np.all(space.high == 1.0)):
        raise ValueError(f"action space {space} is not supported: ONNX export needs the roundup's Box in [-1, 1]")


def build_metadata(
    model: BaseAlgorithm, scenario: str | RoundupConfig | None = None, env_kwargs: Mapping[str, Any] | None = None
) -> dict[str, str]:
    """The ``metadata_props`` :func:`export_onnx` writes: what the input and output mean.

    Keys: ``sb3_roundup_version``, ``algorithm``, ``obs_dim``, ``action_dim``, ``action``, ``input_name``,
    ``output_name``, ``observation_layout`` (JSON of :func:`layout_to_dict`); with a scenario also
    ``scenario`` (its preset name, or ``"custom"`` for a ``RoundupConfig``), ``env_kwargs`` (JSON),
    ``config`` (the resolved ``RoundupConfig`` as JSON), ``max_turn_rate`` (rad/s) and ``dt`` (s).
    Every value is a string, as ONNX stores them.

    :raises ValueError: for an unsupported model, a missing scenario for an SB3 model, or a scenario
        whose observations do not fit the model.
    """
    from sb3_roundup import __version__

    name = algorithm_name(model)
    _check_action_space(model)
    config = _scenario_config(scenario, env_kwargs)
    layout = _model_layout(model, name, config, scenario)
    metadata = {
        "sb3_roundup_version": __version__,
        "algorithm": name,
        "obs_dim": str(layout.size),
        "action_dim": str(model.action_space.shape[0]),
        "action": ACTION_DESCRIPTION,
        "input_name": INPUT_NAME,
        "output_name": OUTPUT_NAME,
        "observation_layout": json.dumps(layout_to_dict(layout)),
    }
    if config is not None:
        metadata |= {
            "scenario": scenario if isinstance(scenario, str) else "custom",
            "env_kwargs": json.dumps(dict(env_kwargs or {}), sort_keys=True),
            "config": json.dumps(config.to_dict(), sort_keys=True),
            "max_turn_rate": repr(config.max_turn_rate),
            "dt": repr(config.dt),
        }
    return metadata


# ------------------------------------------------------------------ export
def _require_onnx() -> Any:
    try:
        import onnx
    except ImportError as error:
        raise ImportError("ONNX export needs the onnx package: pip install 'sb3-roundup[onnx]'") from error
    return onnx


@contextlib.contextmanager
def _on_cpu_in_eval(module: nn.Module) -> Iterator[nn.Module]:
    """``module`` on the CPU in eval mode for the duration; the caller's model is left as it was.

    A CPU module is used in place and its submodules' training flags are put back afterwards; one on
    another device is copied to the CPU, so the model itself never moves.
    """
    if any(t.device.type != "cpu" for t in [*module.parameters(), *module.buffers()]):
        module = copy.deepcopy(module).cpu()
    modes = [(m, m.training) for m in module.modules()]
    module.eval()
    try:
        yield module
    finally:
        for m, training in modes:
            m.train(training)


def export_onnx(
    model: BaseAlgorithm,
    path: str | os.PathLike[str],
    opset: int = 17,
    *,
    scenario: str | RoundupConfig | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
) -> Path:
    """Write ``model``'s decentralised actor alone as an ONNX file, with the observation layout in its metadata.

    The graph's input ``observation`` is ``(batch, obs_dim)`` float32 with a dynamic batch axis; its
    output ``action`` is ``(batch, 1)``, the deterministic heading rate as a fraction of
    ``max_turn_rate`` in [-1, 1] (what ``model.predict(obs, deterministic=True)`` gives). It is traced
    on the CPU in eval mode with torch's TorchScript exporter, which needs no package beyond torch;
    the metadata is then added with ``onnx`` and the file written atomically (a crash never leaves
    a truncated file at ``path``).

    :param model: a GCMSA, MADDPG, MAPPO, TD3, DDPG, SAC, TQC or PPO model on a roundup env.
    :param path: where to write; ``.onnx`` is appended if it has no suffix.
    :param opset: ONNX opset version of the graph, at least 13.
    :param scenario: the preset name (or ``RoundupConfig``) the model was trained on. Required for the
        SB3 models, whose observation layout is built from it; optional for GCMSA, MADDPG and MAPPO,
        which carry their layout, and then checked against it. With it the metadata also hold the config.
    :param env_kwargs: ``RoundupConfig`` overrides the model was trained with (the zoo's ``env_kwargs``).
    :return: the path written.
    :raises ValueError: for an unsupported model type, a missing scenario for an SB3 model, a scenario
        that does not fit the model's observations, or an opset below 13.
    """
    if not isinstance(opset, int) or isinstance(opset, bool) or opset < MIN_OPSET:
        raise ValueError(f"opset={opset!r} is invalid: must be an integer >= {MIN_OPSET} (GCMSA's attention needs it)")
    onnx = _require_onnx()
    metadata = build_metadata(model, scenario, env_kwargs)
    obs_dim = int(metadata["obs_dim"])
    with _on_cpu_in_eval(actor_module(model)) as actor, th.no_grad():
        buffer = io.BytesIO()
        with warnings.catch_warnings():
            # The TorchScript exporter is deprecated in favour of the dynamo one (which needs onnxscript and
            # onnx-ir); it still exports these small graphs exactly, so its deprecation notices (ours, and
            # one it raises about its own internals) are only noise for whoever exports an actor.
            warnings.filterwarnings("ignore", message=".*legacy TorchScript-based ONNX export", category=DeprecationWarning)
            warnings.filterwarnings("ignore", category=DeprecationWarning, module=r"torch\.onnx\.")
            th.onnx.export(
                actor,
                (th.zeros(2, obs_dim, dtype=th.float32),),
                buffer,
                input_names=[INPUT_NAME],
                output_names=[OUTPUT_NAME],
                dynamic_axes={INPUT_NAME: {0: "batch"}, OUTPUT_NAME: {0: "batch"}},
                opset_version=opset,
                dynamo=False,
            )
    proto = onnx.load_from_string(buffer.getvalue())
    for key, value in metadata.items():
        entry = proto.metadata_props.add()
        entry.key, entry.value = key, value
    proto.doc_string = f"sb3_roundup {metadata['algorithm']} actor: {INPUT_NAME} (batch, obs_dim) -> {OUTPUT_NAME} (batch, 1)"
    onnx.checker.check_model(proto)
    final = with_suffix(path, "onnx")
    with atomic_path(final) as tmp:
        onnx.save(proto, os.fspath(tmp))
    return final


def load_onnx_metadata(path: str | os.PathLike[str]) -> dict[str, str]:
    """The ``metadata_props`` of an ONNX file as a dict of strings (JSON values are left as text).

    Only the graph's header is needed, but ``onnx`` reads the whole (small) file. Decode the layout
    with ``layout_from_dict(json.loads(metadata["observation_layout"]))``.
    """
    onnx = _require_onnx()
    proto = onnx.load(os.fspath(path), load_external_data=False)
    return {entry.key: entry.value for entry in proto.metadata_props}

"""Start a new run's actor from a saved model's actor, as a curriculum from an easier preset.

GCMSA's actor encodes each entity token with a shared encoder per type and attends over the set
(``sb3_roundup.policies.gcmsa``), so none of its weights depends on how many UAVs, targets or
obstacles a preset has: an actor trained on roundup-4v1 can act on roundup-6v2 as it is. The
critic reads each agent's whole flat observation and starts fresh; the ``critic_warmup``
hyperparameter then keeps the transferred actor still until the critic has learned something.
MADDPG's and SB3's actors read the flat observation, so they transfer only between presets of the
same layout (or through an observation view, ``sb3_roundup.env.views``, that shows one as the other).
"""

from __future__ import annotations

from pathlib import Path

import torch as th

from sb3_roundup.algorithms.base import CentralisedOffPolicyAlgorithm
from sb3_roundup.zoo.models import load_saved

#: Policy arguments that change what an actor computes without changing its weights' shapes (the
#: shapes themselves are compared weight by weight): the source's and the new model's must agree.
ACTOR_SEMANTICS = ("n_heads",)


def transfer_actor(model: CentralisedOffPolicyAlgorithm, source_path: str | Path) -> int:
    """Copy the actor of the model saved at ``source_path`` into ``model``'s actor, actor target and, with
    ``actor_anchor``, the frozen copy the actor loss keeps it near. A Gaussian policy's learned log
    standard deviation (MAPPO's ``log_std``) is part of its actor and is copied too: without it the
    carried actor would explore again at the initial spread, far from what it had learnt.

    :return: the agent-steps the source was trained for (for the run's budget).
    :raises ValueError: if the source is missing, of another algorithm, or its actor is shaped
        differently (names the differing arguments or weights).
    """
    path = Path(source_path)
    source = load_saved(type(model), path, "--init-actor")
    theirs = {name: getattr(source.policy, name, None) for name in ACTOR_SEMANTICS}
    ours = {name: getattr(model.policy, name, None) for name in ACTOR_SEMANTICS}
    differing = [name for name in ACTOR_SEMANTICS if theirs[name] != ours[name]]
    if differing:
        shown = ", ".join(f"{name}={theirs[name]!r} (this run: {ours[name]!r})" for name in differing)
        raise ValueError(f"--init-actor {path}: its actor is built differently: {shown}")
    weights, own = source.actor.state_dict(), model.actor.state_dict()
    if weights.keys() != own.keys():
        raise ValueError(f"--init-actor {path}: its actor has other layers ({sorted(weights)} against {sorted(own)})")
    mismatched = [
        f"{name} {tuple(value.shape)} (this run: {tuple(own[name].shape)})"
        for name, value in weights.items()
        if value.shape != own[name].shape
    ]
    if mismatched:
        raise ValueError(
            f"--init-actor {path}: its actor's weights do not fit this run's actor ({'; '.join(mismatched)}): "
            "the networks are of other sizes, or (MADDPG) the presets have other observation layouts"
        )
    for actor in (model.actor, model.actor_target, model.anchor_actor):
        if actor is not None:  # (the anchor exists with the actor_anchor hyperparameter)
            actor.load_state_dict(weights)
    log_std = getattr(source.policy, "log_std", None)
    if isinstance(log_std, th.nn.Parameter):
        with th.no_grad():
            model.policy.log_std.copy_(log_std)  # (the same algorithm and action space: the same shape)
    return int(source.num_timesteps)

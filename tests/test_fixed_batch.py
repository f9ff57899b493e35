"""GCMSA's and MADDPG's losses and gradients on one fixed batch, pinned to the values in
``tests/data/fixed_batch.json``, and the foreach target update against SB3's: a change made for
speed must leave the mathematics as it was.

After a change that is meant to alter the losses, rewrite the file with
``python tests/test_fixed_batch.py`` and say why in the commit.
"""

import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.utils import polyak_update as sb3_polyak_update

from sb3_roundup import GCMSA, MADDPG, make_vec_env
from sb3_roundup.algorithms.base import polyak_update
from sb3_roundup.algorithms.joint_buffer import JointReplayBufferSamples

PINNED = Path(__file__).parent / "data" / "fixed_batch.json"
ALGOS = {"gcmsa": GCMSA, "maddpg": MADDPG}


def fixed_batch(env, arenas: int) -> JointReplayBufferSamples:
    """Transitions ``(B, N, ...)`` of real arenas after some random flight, with random actions."""
    rng = np.random.default_rng(0)
    obs = env.reset()
    for _ in range(30):
        obs, *_ = env.step(rng.uniform(-1, 1, (env.num_envs, 1)))
    actions = rng.uniform(-1, 1, (env.num_envs, 1))
    next_obs, rewards, dones, _ = env.step(actions)
    n = env.n_agents

    def joint(values):
        return th.as_tensor(np.asarray(values, dtype=np.float32).reshape(arenas, n, -1))

    return JointReplayBufferSamples(joint(obs), joint(actions), joint(next_obs), joint(dones), joint(rewards))


def _grad_norm(module: th.nn.Module) -> float:
    return float(th.sqrt(sum((p.grad**2).sum() for p in module.parameters() if p.grad is not None)))


def losses_and_gradients(name: str) -> dict[str, float]:
    """Both losses, their logged terms and the gradient norms they give, on the fixed batch."""
    env = make_vec_env("roundup-3v1", n_envs=16, seed=0)
    model = ALGOS[name]("MlpPolicy", env, seed=0)
    data = fixed_batch(env, 16)
    model.policy.set_training_mode(True)
    th.manual_seed(0)
    logs: dict[str, list[float]] = defaultdict(list)
    critic_loss, critic_output = model._critic_loss(data, logs)
    critic_loss.backward()
    model.critic.requires_grad_(False)
    actor_loss = model._actor_loss(data, critic_output, logs)
    actor_loss.backward()
    numbers = {"critic_loss": critic_loss.item(), "actor_loss": actor_loss.item()}
    numbers |= {key: float(values[0]) for key, values in sorted(logs.items())}
    return numbers | {"critic_grad_norm": _grad_norm(model.critic), "actor_grad_norm": _grad_norm(model.actor)}


@pytest.mark.parametrize("name", sorted(ALGOS))
def test_losses_and_gradients_on_a_fixed_batch_are_pinned(name):
    pinned = json.loads(PINNED.read_text())[name]
    measured = losses_and_gradients(name)
    assert sorted(measured) == sorted(pinned)
    for key, value in pinned.items():
        assert measured[key] == pytest.approx(value, rel=1e-4, abs=1e-6), key


def test_the_foreach_polyak_update_is_sb3s_bit_for_bit():
    gen = th.Generator().manual_seed(0)
    params = [th.randn(shape, generator=gen) for shape in [(3, 4), (4,), (7, 2, 5)]]
    ours = [th.randn(p.shape, generator=gen) for p in params]
    theirs = [t.clone() for t in ours]
    polyak_update(params, ours, 0.01)
    sb3_polyak_update(params, theirs, 0.01)
    assert all(th.equal(a, b) for a, b in zip(ours, theirs, strict=True))
    with pytest.raises(ValueError, match="3 parameters but 2 target"):
        polyak_update(params, ours[:2], 0.01)


if __name__ == "__main__":
    th.set_num_threads(1)
    PINNED.parent.mkdir(exist_ok=True)
    PINNED.write_text(json.dumps({name: losses_and_gradients(name) for name in sorted(ALGOS)}, indent=2) + "\n")
    print(f"wrote {PINNED}", file=sys.stderr)

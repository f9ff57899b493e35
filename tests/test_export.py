"""ONNX export of the decentralised actor: onnxruntime flies what torch flies, and the file says how to feed it."""

from __future__ import annotations

import json
import os
import re
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
import torch as th

onnx = pytest.importorskip("onnx")
ort = pytest.importorskip("onnxruntime")

from sb3_contrib import TQC  # noqa: E402
from stable_baselines3 import A2C, DDPG, PPO, SAC, TD3  # noqa: E402
from stable_baselines3.common.vec_env import VecMonitor  # noqa: E402

from sb3_roundup import GCMSA, MADDPG, __version__, make_config, make_vec_env  # noqa: E402
from sb3_roundup.env.config import EASY_SETTING  # noqa: E402
from sb3_roundup.env.observation import ObservationLayout  # noqa: E402
from sb3_roundup.zoo.export import (  # noqa: E402
    ACTION_DESCRIPTION,
    export_onnx,
    layout_from_dict,
    layout_to_dict,
    load_onnx_metadata,
)

SCENARIO = "roundup-3v1"
ENV_KWARGS = dict(max_steps=20)
LAYOUT = ObservationLayout.build(3, 1, 1)
DOCS = Path(__file__).resolve().parents[1] / "docs"

OFF_POLICY = dict(learning_starts=120, batch_size=32)
#: name -> (class, constructor arguments, the ``algorithm`` the metadata should name). gSDE variants
#: cover the state-dependent noise distributions, PPO's with its tanh squashing.
MODELS = {
    "gcmsa": (GCMSA, OFF_POLICY, "gcmsa"),
    "maddpg": (MADDPG, OFF_POLICY, "maddpg"),
    "td3": (TD3, OFF_POLICY, "td3"),
    "ddpg": (DDPG, OFF_POLICY, "ddpg"),
    "sac": (SAC, OFF_POLICY, "sac"),
    "sac-sde": (SAC, dict(OFF_POLICY, use_sde=True), "sac"),
    "tqc": (TQC, OFF_POLICY, "tqc"),
    "ppo": (PPO, dict(n_steps=32, batch_size=64, n_epochs=2), "ppo"),
    "ppo-sde-squash": (
        PPO,
        dict(n_steps=32, batch_size=64, n_epochs=2, use_sde=True, policy_kwargs=dict(squash_output=True)),
        "ppo",
    ),
}


@contextmanager
def one_torch_thread():
    """Module fixtures run before conftest's per-test thread limit; keep them off the other core too."""
    previous = th.get_num_threads()
    th.set_num_threads(1)
    try:
        yield
    finally:
        th.set_num_threads(previous)


@contextmanager
def umask(mask: int):
    previous = os.umask(mask)
    try:
        yield
    finally:
        os.umask(previous)


def env(**overrides):
    return VecMonitor(make_vec_env(SCENARIO, n_envs=2, seed=0, **{**ENV_KWARGS, **overrides}))


def session(path: Path) -> ort.InferenceSession:
    options = ort.SessionOptions()
    options.intra_op_num_threads = options.inter_op_num_threads = 1
    return ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])


def run(path_or_session, obs: np.ndarray) -> np.ndarray:
    sess = path_or_session if isinstance(path_or_session, ort.InferenceSession) else session(path_or_session)
    return sess.run(["action"], {"observation": obs})[0]


@pytest.fixture(scope="module")
def observations() -> np.ndarray:
    """About 500 observations from roundup-3v1 under random actions, plus copies with the target unseen.

    The copies zero the target tokens, as an undetected target looks, so GCMSA's attention mask is
    exercised both ways.
    """
    venv = make_vec_env(SCENARIO, n_envs=2, seed=1, **ENV_KWARGS)
    venv.action_space.seed(1)
    rows = [venv.reset()]
    while sum(len(r) for r in rows) < 500:
        rows.append(venv.step(np.stack([venv.action_space.sample() for _ in range(venv.num_envs)]))[0])
    obs = np.concatenate(rows).astype(np.float32)
    unseen = obs[:60].copy()
    unseen[:, LAYOUT.targets.start : LAYOUT.targets.stop] = 0.0
    return np.concatenate([obs, unseen])


@pytest.fixture(scope="module", params=list(MODELS))
def exported(request, tmp_path_factory):
    """``(name, model, path)``: a model trained for a few hundred steps (weights off their init), exported."""
    cls, kwargs, _ = MODELS[request.param]
    with one_torch_thread():
        model = cls("MlpPolicy", env(), seed=0, **kwargs)
        model.learn(300)
    path = export_onnx(model, tmp_path_factory.mktemp(request.param) / "actor.onnx", scenario=SCENARIO, env_kwargs=ENV_KWARGS)
    return request.param, model, path


@pytest.fixture
def maddpg():
    """An untrained MADDPG: the cheapest model, for tests of the file rather than of the numbers."""
    return MADDPG("MlpPolicy", env(), seed=0)


# ------------------------------------------------------------------ the numbers
def test_batch_actions_equal_torch(exported, observations):
    name, model, path = exported
    actions = run(path, observations)
    expected, _ = model.predict(observations, deterministic=True)
    assert actions.shape == (len(observations), 1) and actions.dtype == np.float32
    assert np.all(np.abs(actions) <= 1.0)
    np.testing.assert_allclose(actions, expected, rtol=0, atol=1e-5, err_msg=name)
    assert np.ptp(actions) > 1e-3  # the actor is not a constant (trained weights, varied inputs)


def test_single_observation_equals_torch(exported, observations):
    name, model, path = exported
    sess = session(path)
    for obs in observations[::25]:
        action = run(sess, obs[None])
        expected, _ = model.predict(obs, deterministic=True)
        assert action.shape == (1, 1)
        np.testing.assert_allclose(action[0], expected, rtol=0, atol=1e-5, err_msg=name)


def test_graph_signature(exported):
    """One input ``observation`` (batch, obs_dim) float32 with a named dynamic batch axis, one output ``action``."""
    _, _, path = exported
    sess = session(path)
    (inp,), (out,) = sess.get_inputs(), sess.get_outputs()
    assert (inp.name, inp.shape, inp.type) == ("observation", ["batch", LAYOUT.size], "tensor(float)")
    assert (out.name, out.shape, out.type) == ("action", ["batch", 1], "tensor(float)")


def test_ppo_clips_large_means(observations, tmp_path):
    """PPO's deterministic action is its Gaussian mean clipped to [-1, 1], as ``predict`` does."""
    model = PPO("MlpPolicy", env(), seed=0)
    with th.no_grad():
        model.policy.action_net.weight.mul_(300.0)
    actions = run(export_onnx(model, tmp_path / "actor.onnx", scenario=SCENARIO), observations)
    expected, _ = model.predict(observations, deterministic=True)
    np.testing.assert_allclose(actions, expected, rtol=0, atol=1e-5)
    assert np.mean(np.abs(actions) == 1.0) > 0.1 and np.any(np.abs(actions) < 1.0)  # clipped and not


# ------------------------------------------------------------------ the metadata
def test_metadata_round_trips(exported):
    name, model, path = exported
    metadata = load_onnx_metadata(path)
    layout = model.obs_layout if hasattr(model, "obs_layout") else LAYOUT
    assert layout == LAYOUT
    assert layout_from_dict(json.loads(metadata["observation_layout"])) == layout
    assert json.loads(metadata["observation_layout"]) == layout_to_dict(layout)
    assert list(json.loads(metadata["observation_layout"])) == ["own", "walls", "targets", "teammates", "obstacles"]
    assert metadata["algorithm"] == MODELS[name][2]
    assert metadata["sb3_roundup_version"] == __version__
    assert metadata["scenario"] == SCENARIO
    assert metadata["obs_dim"] == str(LAYOUT.size) and metadata["action_dim"] == "1"
    assert metadata["action"] == ACTION_DESCRIPTION == "heading rate as a fraction of max_turn_rate, in [-1, 1]"
    config = make_config(SCENARIO, **ENV_KWARGS)
    assert json.loads(metadata["config"]) == json.loads(json.dumps(config.to_dict()))
    assert json.loads(metadata["env_kwargs"]) == ENV_KWARGS
    assert float(metadata["max_turn_rate"]) == config.max_turn_rate and float(metadata["dt"]) == config.dt
    # onnxruntime alone reads the same metadata (what a UAV without the onnx package does).
    assert session(path).get_modelmeta().custom_metadata_map == metadata


def test_centralised_models_need_no_scenario(maddpg, tmp_path):
    """GCMSA and MADDPG carry their layout: without a scenario the file has it, and no config."""
    metadata = load_onnx_metadata(export_onnx(maddpg, tmp_path / "actor.onnx"))
    assert layout_from_dict(json.loads(metadata["observation_layout"])) == maddpg.obs_layout
    assert "scenario" not in metadata and "config" not in metadata


def test_env_kwargs_that_change_the_observation(tmp_path, observations):
    """An SB3 model trained with overrides that drop the obstacle: its layout comes from scenario + env_kwargs."""
    model = TD3("MlpPolicy", env(**EASY_SETTING), seed=0)
    path = export_onnx(model, tmp_path / "actor.onnx", scenario=SCENARIO, env_kwargs=EASY_SETTING)
    layout = layout_from_dict(json.loads(load_onnx_metadata(path)["observation_layout"]))
    assert layout == ObservationLayout.build(3, 1, 0) and layout.obstacles.count == 0
    obs = observations[:, : layout.size]  # any values in [-1, 1] of the right width will do
    np.testing.assert_allclose(run(path, obs), model.predict(obs, deterministic=True)[0], rtol=0, atol=1e-5)
    with pytest.raises(ValueError, match=rf"scenario='{SCENARIO}' gives observations of 29 values.*has 25"):
        export_onnx(model, tmp_path / "other.onnx", scenario=SCENARIO)


# ------------------------------------------------------------------ the file
def test_file_permissions_follow_umask_and_no_temporary_is_left(maddpg, tmp_path):
    target = tmp_path / "actor.onnx"
    with umask(0o022):
        assert export_onnx(maddpg, target, scenario=SCENARIO) == target
        assert export_onnx(maddpg, target, scenario=SCENARIO) == target  # replacing an existing file
    assert target.stat().st_mode & 0o777 == 0o644
    assert sorted(p.name for p in tmp_path.iterdir()) == ["actor.onnx"]
    onnx.checker.check_model(onnx.load(str(target)))
    with umask(0o077):
        export_onnx(maddpg, target)
    assert target.stat().st_mode & 0o777 == 0o600


def test_suffix_is_appended_and_folders_created(maddpg, tmp_path):
    path = export_onnx(maddpg, tmp_path / "new" / "actor")
    assert path == tmp_path / "new" / "actor.onnx" and path.is_file()


def test_failed_write_leaves_the_old_file(maddpg, tmp_path, monkeypatch):
    target = export_onnx(maddpg, tmp_path / "actor.onnx")
    before = target.read_bytes()

    def broken_save(proto, path):
        Path(path).write_bytes(b"truncated")
        raise OSError("disk full")

    monkeypatch.setattr(onnx, "save", broken_save)
    with pytest.raises(OSError, match="disk full"):
        export_onnx(maddpg, target)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["actor.onnx"]


def test_export_leaves_the_model_as_it_was(maddpg, tmp_path, observations):
    before, _ = maddpg.predict(observations[:50], deterministic=True)
    maddpg.policy.set_training_mode(True)  # (predict itself sets eval mode)
    export_onnx(maddpg, tmp_path / "actor.onnx")
    assert maddpg.actor.training and maddpg.critic.training
    np.testing.assert_array_equal(maddpg.predict(observations[:50], deterministic=True)[0], before)


def test_opset_is_written_and_checked(maddpg, tmp_path, observations):
    path = export_onnx(maddpg, tmp_path / "actor.onnx", opset=13)
    assert [op.version for op in onnx.load(str(path)).opset_import if op.domain in ("", "ai.onnx")] == [13]
    np.testing.assert_allclose(run(path, observations), maddpg.predict(observations, deterministic=True)[0], rtol=0, atol=1e-5)
    for bad in (11, 13.0, True):
        with pytest.raises(ValueError, match=rf"opset={bad!r} is invalid: must be an integer >= 13"):
            export_onnx(maddpg, tmp_path / "other.onnx", opset=bad)


# ------------------------------------------------------------------ the errors
def test_unsupported_model_type_is_refused(tmp_path):
    model = A2C("MlpPolicy", env(), seed=0)
    with pytest.raises(ValueError, match=r"type A2C is not supported.*supported: GCMSA, MADDPG, DDPG, TD3, SAC, TQC, PPO"):
        export_onnx(model, tmp_path / "actor.onnx", scenario=SCENARIO)
    with pytest.raises(ValueError, match="type str is not supported"):
        export_onnx("gcmsa.zip", tmp_path / "actor.onnx", scenario=SCENARIO)
    assert not any(tmp_path.iterdir())


def test_sb3_model_needs_a_scenario(tmp_path):
    model = TD3("MlpPolicy", env(), seed=0)
    with pytest.raises(ValueError, match=r"scenario=None is invalid for a TD3 model"):
        export_onnx(model, tmp_path / "actor.onnx")
    with pytest.raises(ValueError, match=r"env_kwargs=\{'max_steps': 20\} were given without a scenario"):
        export_onnx(model, tmp_path / "actor.onnx", env_kwargs=ENV_KWARGS)
    with pytest.raises(ValueError, match=r"unknown scenario 'roundup-9v9'"):
        export_onnx(model, tmp_path / "actor.onnx", scenario="roundup-9v9")
    assert not any(tmp_path.iterdir())


def test_scenario_must_fit_the_model(maddpg, tmp_path):
    with pytest.raises(ValueError, match=r"scenario='roundup-4v1' gives observations of 34 values.*trained on 29"):
        export_onnx(maddpg, tmp_path / "actor.onnx", scenario="roundup-4v1")
    td3 = TD3("MlpPolicy", env(), seed=0)
    with pytest.raises(ValueError, match=r"scenario='roundup-4v1' gives observations of 34 values.*has 29"):
        export_onnx(td3, tmp_path / "actor.onnx", scenario="roundup-4v1")


# ------------------------------------------------------------------ the docs
def docs_example() -> str:
    """The Python block of the "ONNX export" section of docs/zoo.md."""
    section = re.search(r"^## ONNX export\n(.*?)(?=^## |\Z)", (DOCS / "zoo.md").read_text(), re.S | re.M)
    assert section, "docs/zoo.md has no '## ONNX export' section"
    (block,) = re.findall(r"```python\n(.*?)```", section.group(1), flags=re.S)
    return block


def test_docs_example_flies_with_onnxruntime_alone(maddpg, tmp_path, monkeypatch):
    block = docs_example()
    assert "torch" not in block and "sb3" not in block and "stable_baselines3" not in block
    export_onnx(maddpg, tmp_path / "actor.onnx", scenario=SCENARIO, env_kwargs=ENV_KWARGS)
    monkeypatch.chdir(tmp_path)
    scope: dict = {}
    exec(compile(block, "docs ONNX example", "exec"), scope)
    config = make_config(SCENARIO, **ENV_KWARGS)
    assert -1.0 <= scope["action"] <= 1.0
    assert abs(scope["turn"]) <= config.max_turn_per_step + 1e-12

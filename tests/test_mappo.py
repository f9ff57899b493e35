"""MAPPO: the networks' shapes for any team, a value that reads the whole arena (and only as a set),
the truncation bootstrap from the arena's terminal observations, save / load, reproducibility, ONNX
export, the zoo's run folder, and learning on the easy setting."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnvWrapper

from sb3_roundup import MAPPO, make_vec_env
from sb3_roundup.algorithms.rollout_buffer import ArenaRolloutBuffer
from sb3_roundup.env.config import EASY_SETTING
from sb3_roundup.env.views import VIEWS, ReductionView, ViewedVecEnv
from sb3_roundup.evaluation import model_policy, random_policy, run_episodes
from sb3_roundup.policies import attention
from sb3_roundup.zoo.safe_load import load_model_file

#: Rollouts of a few steps: tests of the machinery, not of learning.
SHORT = dict(n_steps=8, batch_size=8, n_epochs=2)


def model_on(scenario="roundup-3v1", n_envs=2, view=None, seed=0, **kwargs):
    env = make_vec_env(scenario, n_envs=n_envs, seed=seed, max_steps=20)
    if view is not None:
        env = ViewedVecEnv(env, VIEWS[view])
    return MAPPO("MlpPolicy", env, seed=seed, **{**SHORT, **kwargs})


def arena_observations(model, n_steps=5, seed=0):
    """``(B, N, obs_dim)`` observations of the model's env after a few random steps (targets may be seen)."""
    env = model.get_env()
    obs = env.reset()
    rng = np.random.default_rng(seed)
    for _ in range(n_steps):
        obs = env.step(rng.uniform(-1, 1, (env.num_envs, 1)))[0]
    return th.as_tensor(obs).view(env.num_envs // model.n_agents, model.n_agents, -1)


def params(model):
    return {k: v.clone() for k, v in model.policy.state_dict().items()}


@pytest.mark.parametrize(
    "scenario, view, n_agents",
    [("roundup-3v1", None, 3), ("roundup-4v1", None, 4), ("roundup-8v2", None, 8), ("roundup-6v2", "as-4v1", 6)],
)
def test_actor_and_value_shapes_for_any_team(scenario, view, n_agents):
    model = model_on(scenario, n_envs=3, view=view)
    obs = arena_observations(model)
    assert model.n_agents == n_agents and obs.shape == (3, n_agents, model.obs_layout.size)
    with th.no_grad():
        actions, values, log_prob = model.policy(obs)
        normalized, evaluated_log_prob, entropy = model.policy.evaluate_actions(obs, actions)
    assert actions.shape == (3, n_agents, 1) and values.shape == log_prob.shape == (3, n_agents)
    assert normalized.shape == evaluated_log_prob.shape == entropy.shape == (3, n_agents)
    th.testing.assert_close(evaluated_log_prob, log_prob)
    flat = obs.reshape(3 * n_agents, -1).numpy()
    assert model.predict(flat, deterministic=True)[0].shape == (3 * n_agents, 1)  # decentralised: one row per UAV
    one_uav = model.predict(flat[:1], deterministic=True)[0]
    np.testing.assert_allclose(one_uav, model.predict(flat, deterministic=True)[0][:1], rtol=0, atol=1e-6)


def test_value_of_an_agent_reads_every_teammate():
    model = model_on("roundup-4v1")
    obs = arena_observations(model).requires_grad_(True)
    model.policy.predict_values(obs)[0, 0].backward()
    grad = obs.grad.abs().sum(dim=-1)  # (B, N): how much V_0 of arena 0 moves with each agent's observation
    assert (grad[0] > 0).all(), grad[0]  # its own and each of its three teammates'
    assert (grad[1] == 0).all()  # and nothing of the other arena


def test_value_treats_teammates_as_a_set():
    model = model_on("roundup-6v2", n_envs=4)
    obs = arena_observations(model, n_steps=10)
    with th.no_grad():
        values = model.policy.predict_values(obs)
        for perm in ([0, 2, 1, 5, 4, 3], [3, 4, 5, 0, 1, 2], [1, 0, 2, 3, 4, 5]):
            # Relabelling the agents relabels their values and nothing else: V_i is invariant to the order of i's teammates.
            th.testing.assert_close(model.policy.predict_values(obs[:, perm]), values[:, perm], rtol=0, atol=1e-5)
        changed = obs.clone()
        changed[:, 1:] = changed[:, 1:].flip(dims=[-2])  # agent 0 sees the same teammates, others swap places
        th.testing.assert_close(model.policy.predict_values(changed)[:, 0], values[:, 0], rtol=0, atol=1e-5)
        assert not th.allclose(values[:, 0], values[:, 1])  # (the agents' values do differ)


def test_rollout_buffer_hands_out_whole_arena_steps():
    env = make_vec_env("roundup-4v1", n_envs=3)
    buffer = ArenaRolloutBuffer(5, env.observation_space, env.action_space, "cpu", n_envs=12, n_agents=4)
    for t in range(5):
        obs = np.zeros((12, env.observation_space.shape[0]), np.float32)
        obs[:, 0], obs[:, 1] = t, np.arange(12)  # each row says its step and slot
        buffer.add(obs, np.zeros((12, 1)), np.zeros(12), np.zeros(12), th.as_tensor(100.0 * t + np.arange(12)), th.zeros(12))
    seen = []
    for batch in buffer.get(4):
        assert batch.observations.shape[1:] == (4, env.observation_space.shape[0]) and batch.old_values.shape[1:] == (4,)
        steps, slots = batch.observations[..., 0], batch.observations[..., 1]
        assert (steps == steps[:, :1]).all()  # one step per row, and the four slots of one arena in order
        assert (slots == slots[:, :1] + th.arange(4)).all() and (slots[:, 0] % 4 == 0).all()
        th.testing.assert_close(batch.old_values, (100.0 * steps + slots).float())
        seen += [(int(t), int(s)) for t, s in zip(steps[:, 0], slots[:, 0], strict=True)]
    assert sorted(seen) == [(t, 4 * k) for t in range(5) for k in range(3)]  # every arena-step exactly once
    with pytest.raises(ValueError, match="cannot be grouped into arenas of n_agents=5"):
        ArenaRolloutBuffer(5, env.observation_space, env.action_space, "cpu", n_envs=12, n_agents=5)


class _Recorder(VecEnvWrapper):
    """Keeps each step's rewards, dones and infos as the env returned them."""

    def __init__(self, venv):
        super().__init__(venv)
        self.steps = []

    def reset(self):
        return self.venv.reset()

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        self.steps.append((rewards.copy(), dones.copy(), infos))
        return obs, rewards, dones, infos


def test_truncated_episodes_bootstrap_from_the_arenas_terminal_observations():
    recorder = _Recorder(make_vec_env("roundup-3v1", n_envs=2, seed=0, max_steps=5))
    model = MAPPO("MlpPolicy", recorder, seed=0, n_steps=7, batch_size=7)
    _, callback = model._setup_learn(7 * recorder.num_envs, callback=None)
    assert model.collect_rollouts(model.env, callback, model.rollout_buffer, n_rollout_steps=7)
    buffer = model.rollout_buffer
    cut = [t for t, (_, dones, _) in enumerate(recorder.steps) if dones.any()]
    assert cut == [4]  # every arena's time limit, at its fifth step
    for t, (rewards, _, infos) in enumerate(recorder.steps):
        if t not in cut:
            np.testing.assert_allclose(buffer.rewards[t], rewards, rtol=0, atol=1e-6)
            continue
        assert all(info["TimeLimit.truncated"] for info in infos)
        terminal = th.as_tensor(np.stack([info["terminal_observation"] for info in infos])).view(2, 3, -1)
        with th.no_grad():
            bootstrap = model.policy.predict_values(terminal).reshape(-1).numpy()
            after_reset = model.policy.predict_values(th.as_tensor(buffer.observations[t + 1]).view(2, 3, -1))
        np.testing.assert_allclose(buffer.rewards[t], rewards + model.gamma * bootstrap, rtol=1e-5, atol=1e-5)
        assert not np.allclose(bootstrap, after_reset.reshape(-1).numpy())  # the terminal observations, not the reset ones
        assert (buffer.episode_starts[t + 1] == 1).all()  # and GAE does not run across the episode's end


def test_only_the_time_limit_is_bootstrapped_and_arenas_end_whole():
    model = model_on("roundup-3v1", n_envs=3)
    obs = arena_observations(model).numpy()
    dones = np.repeat([True, True, False], 3)
    infos = [{"terminal_observation": obs[k, i], "TimeLimit.truncated": k == 0} for k in range(3) for i in range(3)]
    for info in infos[6:]:  # arena 2 runs on
        del info["terminal_observation"], info["TimeLimit.truncated"]
    values = model._truncation_values(dones, infos, (3, 3))
    with th.no_grad():
        expected = model.policy.predict_values(th.as_tensor(obs[:1])).reshape(-1).numpy()
    np.testing.assert_allclose(values[:3], expected, rtol=1e-6)  # arena 0: cut by the time limit
    assert (values[3:] == 0).all()  # arena 1 ended by a capture, arena 2 goes on: nothing to bootstrap
    del infos[1]["terminal_observation"]
    with pytest.raises(RuntimeError, match=r"slots \[1\] have no terminal_observation"):
        model._truncation_values(dones, infos, (3, 3))


def test_update_folds_the_attention_and_updates_as_the_general_path(monkeypatch):
    def one_update(fold_from):
        monkeypatch.setattr(attention, "FOLD_FROM_TOKENS", fold_from)
        model = model_on("roundup-6v2")  # 2 targets, 5 teammates, obstacles: enough tokens to fold
        model.learn(model.n_steps * model.n_envs)  # one rollout, one update
        return params(model)

    folded, general = one_update(4), one_update(10**6)
    assert folded.keys() == general.keys()
    for name in folded:
        th.testing.assert_close(folded[name], general[name], rtol=1e-4, atol=1e-5, msg=name)
    # The update did move the weights (the check is not of two untrained models).
    untrained = params(model_on("roundup-6v2"))
    assert any(not th.equal(folded[name], untrained[name]) for name in folded if name.startswith("actor."))


def test_mappo_train_folds_inside_and_acts_on_the_general_path():
    model = model_on("roundup-6v2")
    seen = []
    attentions = [m for m in model.policy.modules() if isinstance(m, attention.SoftAttention)]
    original = model._train_epochs
    model._train_epochs = lambda: (seen.append([a.fold for a in attentions]), original())[1]
    model.learn(model.n_steps * model.n_envs)
    assert seen and all(all(flags) for flags in seen)
    assert not any(a.fold for a in attentions)


def test_save_load_round_trip(tmp_path):
    model = model_on("roundup-3v1")
    model.learn(2 * 8 * 6)
    obs = arena_observations(model, seed=1)
    flat = obs.reshape(-1, obs.shape[-1]).numpy()
    actions = model.predict(flat, deterministic=True)[0]
    with th.no_grad():
        values = model.policy.predict_values(obs)
    assert float(model.policy.value_norm.debiasing) > 0  # the value normaliser has statistics to keep
    model.save(tmp_path / "mappo.zip")

    env = make_vec_env("roundup-3v1", n_envs=2, seed=5, max_steps=20)
    for loaded in (MAPPO.load(tmp_path / "mappo.zip", env=env), load_model_file(MAPPO, tmp_path / "mappo.zip", env=env)):
        for key, value in params(model).items():
            assert th.equal(value, loaded.policy.state_dict()[key]), key
        np.testing.assert_array_equal(loaded.predict(flat, deterministic=True)[0], actions)
        with th.no_grad():
            th.testing.assert_close(loaded.policy.predict_values(obs), values, rtol=0, atol=0)
        assert (loaded.n_agents, loaded.obs_layout, loaded.batch_size) == (model.n_agents, model.obs_layout, 8)
        loaded.learn(8 * 6, reset_num_timesteps=False)  # training goes on after a load
        assert loaded.num_timesteps > model.num_timesteps
    alone = MAPPO.load(tmp_path / "mappo.zip")  # no env: predict only
    np.testing.assert_array_equal(alone.predict(flat, deterministic=True)[0], actions)

    with pytest.raises(ValueError, match="Observation spaces do not match"):
        MAPPO.load(tmp_path / "mappo.zip", env=make_vec_env("roundup-4v1", n_envs=1))
    with pytest.raises(ValueError, match=r"trained with 3 agents per arena.*the env has 6 agents"):
        model.set_env(ViewedVecEnv(make_vec_env("roundup-6v2", n_envs=1), ReductionView(n_uavs=3, n_targets=1)))
    with pytest.raises(ValueError, match="does not tell how its slots group into arenas"):
        MAPPO("MlpPolicy", DummyVecEnv([lambda: gym.make("Pendulum-v1")]))


def test_value_warmup_holds_the_actor_for_its_rollouts_then_lets_it_learn():
    model = model_on("roundup-3v1", value_warmup=2)
    rollout = 8 * 6  # n_steps x slots
    actor_keys = [key for key in model.policy.state_dict() if key.startswith("actor.") or key == "log_std"]
    value_keys = [key for key in model.policy.state_dict() if key.startswith("value.")]
    assert actor_keys and value_keys
    start = params(model)
    model.learn(2 * rollout)
    warmed = params(model)
    assert all(th.equal(start[key], warmed[key]) for key in actor_keys)
    assert any(not th.equal(start[key], warmed[key]) for key in value_keys)
    model.learn(rollout, reset_num_timesteps=False)  # the third rollout trains the actor too
    assert any(not th.equal(warmed[key], model.policy.state_dict()[key]) for key in actor_keys)
    with pytest.raises(ValueError, match=r"value_warmup=-1 is invalid"):
        model_on("roundup-3v1", value_warmup=-1)


def test_two_seeded_runs_are_identical():
    def run():
        model = model_on("roundup-3v1", seed=3)
        model.learn(3 * 8 * 6)
        return params(model)

    first, second = run(), run()
    for key in first:
        assert th.equal(first[key], second[key]), key


def test_onnx_export_flies_what_torch_flies(tmp_path):
    pytest.importorskip("onnx")
    ort = pytest.importorskip("onnxruntime")
    from sb3_roundup.zoo.export import export_onnx, load_onnx_metadata

    model = model_on("roundup-6v2", n_envs=4)
    model.learn(8 * 24)
    obs = arena_observations(model, n_steps=12).reshape(-1, model.obs_layout.size).numpy()
    path = export_onnx(model, tmp_path / "actor.onnx", scenario="roundup-6v2", env_kwargs={"max_steps": 20})
    assert load_onnx_metadata(path)["algorithm"] == "mappo"  # not "ppo", which MAPPO subclasses
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])

    def fly(x):
        return session.run(["action"], {"observation": x})[0]

    np.testing.assert_allclose(fly(obs), model.predict(obs, deterministic=True)[0], rtol=0, atol=1e-5)
    np.testing.assert_allclose(fly(obs[:1]), model.predict(obs[:1], deterministic=True)[0], rtol=0, atol=1e-5)
    with th.no_grad():
        model.policy.actor.head[-1].bias += 5.0  # means far outside [-1, 1]: both clip them
    path = export_onnx(model, tmp_path / "clipped.onnx")
    clipped = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"]).run(["action"], {"observation": obs})[0]
    assert (model.predict(obs, deterministic=True)[0] == 1.0).all() and (clipped == 1.0).all()


def test_zoo_trains_resumes_and_plays_a_run(tmp_path):
    from sb3_roundup.zoo.models import load_for_scenario
    from sb3_roundup.zoo.train import TrainArgs, resume, train

    hyperparams = {"n_envs": 2, "n_steps": 20, "batch_size": 20, "n_epochs": 2}
    args = TrainArgs(
        "mappo",
        "roundup-3v1",
        n_timesteps=360,
        log_folder=str(tmp_path),
        hyperparams=hyperparams,
        env_kwargs={"max_steps": 20},
        eval_freq=120,
        eval_episodes=2,
        n_eval_envs=2,
        save_freq=120,
        verbose=0,
    )
    folder = train(args)
    model = load_for_scenario("mappo", folder / "roundup-3v1.zip", "roundup-3v1", {"max_steps": 20})
    assert isinstance(model, MAPPO) and model.num_timesteps == 360 and model.n_steps == 20
    # A run killed after its first checkpoint: the newer checkpoints never written, resumed from the first.
    checkpoints = folder / "checkpoints"
    for later in ("rl_model_240_steps.zip", "rl_model_360_steps.zip"):
        (checkpoints / later).unlink()
    (checkpoints / "latest.yml").write_text("timesteps: 120\nmodel: rl_model_120_steps.zip\nreplay_buffer: null\n")
    resume(folder)
    assert sorted(p.name for p in checkpoints.glob("rl_model_*.zip")) == [
        "rl_model_120_steps.zip",
        "rl_model_240_steps.zip",
        "rl_model_360_steps.zip",
    ]
    assert load_for_scenario("mappo", folder / "roundup-3v1.zip", "roundup-3v1", {"max_steps": 20}).num_timesteps == 360


def test_mappo_learns_to_round_up_on_the_easy_setting():
    """Well under a minute of CPU training gives a clearly non-trivial success rate where random play
    never succeeds (the bar is learning, not a score, as for GCMSA in tests/test_learning.py)."""
    env = make_vec_env("roundup-3v1", n_envs=16, seed=0, **EASY_SETTING)
    model = MAPPO("MlpPolicy", env, seed=0, n_steps=50, batch_size=200, n_epochs=10, learning_rate=1e-3)
    model.learn(36_000)
    trained = run_episodes("roundup-3v1", model_policy(model), n_episodes=50, seed=10_000, **EASY_SETTING)
    random = run_episodes("roundup-3v1", random_policy(0), n_episodes=50, seed=10_000, **EASY_SETTING)
    assert random.success_rate == 0.0
    assert trained.success_rate >= 0.3, trained.summary()
    assert trained.team_reward.mean() > random.team_reward.mean() + 20

"""An actor carried over from another preset (``--init-actor``), a critic that learns alone for a
while under it (``critic_warmup``), the anchor that keeps the actor near where it started, and the
actor averaged over a run's checkpoints. How ``compare`` plans and finds a recipe's stages is in
``test_recipes.py``."""

from collections import defaultdict

import numpy as np
import pytest
import torch as th
import torch.nn.functional as F
import yaml

from sb3_roundup import GCMSA, MADDPG, MAPPO, make_vec_env
from sb3_roundup.policies.gcmsa import GCMSAActor
from sb3_roundup.zoo import shipped
from sb3_roundup.zoo.averaging import average_actor, averaged_model_path
from sb3_roundup.zoo.shipped import _first_stage, model_card
from sb3_roundup.zoo.train import TrainArgs
from sb3_roundup.zoo.transfer import transfer_actor

SHORT = dict(learning_starts=60, batch_size=16, buffer_size=5000)


def saved(algo, scenario, tmp_path, **kwargs):
    model = algo("MlpPolicy", make_vec_env(scenario, n_envs=2, seed=0, max_steps=20), seed=0, **SHORT, **kwargs)
    model.learn(100)
    path = tmp_path / f"{algo.__name__}-{scenario}.zip"
    model.save(path)
    return model, path


def test_a_gcmsa_actor_from_roundup_4v1_acts_the_same_on_roundup_6v2(tmp_path):
    source, path = saved(GCMSA, "roundup-4v1", tmp_path)
    env = make_vec_env("roundup-6v2", n_envs=2, seed=0, max_steps=20)
    model = GCMSA("MlpPolicy", env, seed=1, **SHORT)
    assert transfer_actor(model, path) == source.num_timesteps
    for key, value in source.actor.state_dict().items():
        assert th.equal(model.actor.state_dict()[key], value), key
        assert th.equal(model.actor_target.state_dict()[key], value), key
    # The 6v2 model's actions are what the 4v1 weights compute on 6v2 observations.
    p = source.policy
    reference = GCMSAActor(model.obs_layout, 1, p.embed_dim, p.n_heads, p.net_arch, p.latent_dim)
    reference.load_state_dict(source.actor.state_dict())
    obs = env.reset()
    with th.no_grad():
        expected = reference(th.as_tensor(obs).reshape(2, 6, -1), extras=False).actions.reshape(-1, 1).numpy()
    np.testing.assert_allclose(model.predict(obs, deterministic=True)[0], expected, rtol=1e-6, atol=1e-6)
    model.learn(200)  # and it trains on from there


def test_an_actor_that_does_not_fit_is_refused_with_the_reason(tmp_path):
    _, path = saved(MADDPG, "roundup-4v1", tmp_path)
    other_layout = MADDPG("MlpPolicy", make_vec_env("roundup-6v2", n_envs=2, seed=0), **SHORT)
    with pytest.raises(ValueError, match=r"do not fit this run's actor \(net\.0\.0\.weight"):
        transfer_actor(other_layout, path)
    _, gcmsa_path = saved(GCMSA, "roundup-4v1", tmp_path)
    other_heads = GCMSA("MlpPolicy", make_vec_env("roundup-6v2", n_envs=2, seed=0), policy_kwargs=dict(n_heads=2), **SHORT)
    with pytest.raises(ValueError, match=r"n_heads=4 \(this run: 2\)"):
        transfer_actor(other_heads, gcmsa_path)
    with pytest.raises(ValueError, match="MADDPGPolicy is not one of GCMSA's"):
        transfer_actor(other_heads, path)  # a MADDPG zip
    with pytest.raises(ValueError, match="does not exist"):
        transfer_actor(other_heads, tmp_path / "missing.zip")


@pytest.mark.parametrize("algo", [GCMSA, MADDPG])
def test_the_actor_anchor_holds_the_transferred_actor_survives_saving_and_fades(algo, tmp_path):
    _, path = saved(algo, "roundup-4v1", tmp_path)
    env = make_vec_env("roundup-4v1", n_envs=2, seed=0, max_steps=20)
    model = algo("MlpPolicy", env, seed=1, actor_anchor=5.0, actor_anchor_steps=4, **SHORT)
    transfer_actor(model, path)
    start = {k: v.clone() for k, v in model.actor.state_dict().items()}
    assert all(th.equal(model.anchor_actor.state_dict()[k], v) for k, v in start.items())
    model.learn(SHORT["learning_starts"] + 8)  # a few updates
    assert any(not th.equal(model.actor.state_dict()[k], v) for k, v in start.items())  # the actor moves...
    assert all(th.equal(model.anchor_actor.state_dict()[k], v) for k, v in start.items())  # ...its anchor does not
    # Saved and loaded with the model (a resumed run keeps its anchor).
    model.save(tmp_path / "anchored.zip")
    loaded = algo.load(tmp_path / "anchored.zip", env=env)
    assert all(th.equal(loaded.anchor_actor.state_dict()[k], v) for k, v in start.items())
    # The term is the weight times the mean squared distance from the anchor's actions, falling to 0.
    data = model.replay_buffer.sample(16)
    own = model.actor(data.observations)
    logs = defaultdict(list)
    model._n_updates = 1
    expected = 5.0 * 0.75 * F.mse_loss(own.actions, model.anchor_actor(data.observations, extras=False).actions)
    assert th.allclose(model._anchor_loss(data, own, logs), expected)
    model._n_updates = 4
    assert model._anchor_loss(data, own, logs).item() == 0.0
    assert logs["anchor_weight"] == [3.75, 0.0]


def test_no_anchor_without_the_hyperparameter_and_bad_values_are_refused():
    env = make_vec_env("roundup-3v1", n_envs=2, seed=0)
    assert GCMSA("MlpPolicy", env, **SHORT).anchor_actor is None
    with pytest.raises(ValueError, match=r"actor_anchor=-1.0 is invalid"):
        GCMSA("MlpPolicy", env, actor_anchor=-1.0, **SHORT)
    with pytest.raises(ValueError, match=r"actor_anchor_steps=0.5 is invalid"):
        MADDPG("MlpPolicy", env, actor_anchor=1.0, actor_anchor_steps=0.5, **SHORT)


def test_critic_warmup_trains_the_critic_and_its_target_alone_then_both():
    model = GCMSA("MlpPolicy", make_vec_env("roundup-3v1", n_envs=2, seed=0, max_steps=20), seed=0, critic_warmup=6, **SHORT)
    model.learn(SHORT["learning_starts"])  # fills the buffer, no update yet

    def snapshot():
        return [
            [p.detach().clone() for p in net.parameters()]
            for net in (model.actor, model.actor_target, model.critic, model.critic_target)
        ]

    def moved(before, after):
        return [any(not th.equal(a, b) for a, b in zip(old, new, strict=True)) for old, new in zip(before, after, strict=True)]

    start = snapshot()
    model.train(gradient_steps=6, batch_size=16)
    assert moved(start, warm := snapshot()) == [False, False, True, True]  # actor, actor target, critic, critic target
    model.train(gradient_steps=2, batch_size=16)
    assert moved(warm, snapshot()) == [True, True, True, True]
    with pytest.raises(ValueError, match="critic_warmup=-1 is invalid"):
        GCMSA("MlpPolicy", make_vec_env("roundup-3v1", n_envs=2, seed=0), critic_warmup=-1)


def test_a_mappo_actor_carries_its_mean_and_its_spread_to_a_larger_team(tmp_path):
    source = MAPPO("MlpPolicy", make_vec_env("roundup-4v1", n_envs=2, seed=0, max_steps=20), seed=0, n_steps=8, batch_size=8)
    with th.no_grad():
        source.policy.log_std.fill_(-1.3)
    source.save(tmp_path / "source.zip")
    model = MAPPO("MlpPolicy", make_vec_env("roundup-6v2", n_envs=2, seed=0, max_steps=20), seed=1, n_steps=8, batch_size=8)
    value_before = {name: v.clone() for name, v in model.policy.value.state_dict().items()}
    transfer_actor(model, tmp_path / "source.zip")
    for name, value in source.actor.state_dict().items():
        assert th.equal(model.actor.state_dict()[name], value), name
    assert th.equal(model.policy.log_std, th.full_like(model.policy.log_std, -1.3))
    for name, value in model.policy.value.state_dict().items():  # the value starts fresh
        assert th.equal(value, value_before[name]), name


def test_init_actor_and_trained_agent_exclude_each_other():
    with pytest.raises(ValueError, match="--init-actor and --trained-agent exclude each other"):
        TrainArgs(algo="gcmsa", env="roundup-6v2", init_actor="a.zip", trained_agent="b.zip")


def test_only_a_run_with_an_actor_to_start_from_may_train_nothing():
    with pytest.raises(ValueError, match=r"--n-timesteps=0 is invalid: must be >= 1, or 0 with --init-actor"):
        TrainArgs(algo="gcmsa", env="roundup-6v2", n_timesteps=0)
    with pytest.raises(ValueError, match=r"--n-timesteps=-5 is invalid"):
        TrainArgs(algo="gcmsa", env="roundup-6v2", n_timesteps=-5, init_actor="a.zip")


@pytest.mark.parametrize("algo", [GCMSA, MAPPO])
def test_the_averaged_actor_is_the_mean_of_the_checkpoints_actors(tmp_path, algo):
    if algo is MAPPO:  # on-policy: no target actor
        model = MAPPO(
            "MlpPolicy", make_vec_env("roundup-4v1", n_envs=2, seed=0, max_steps=20), seed=0, n_steps=8, batch_size=8
        )
        model.learn(64)
    else:
        model, _ = saved(algo, "roundup-4v1", tmp_path)
    algo_name = algo.__name__.lower()
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    first = {name: value.clone() for name, value in model.actor.state_dict().items()}
    model.save(run / "checkpoints" / "rl_model_100_steps.zip")
    with th.no_grad():
        for parameter in model.actor.parameters():
            parameter.add_(1.0)
    model.save(run / "checkpoints" / "rl_model_200_steps.zip")
    model.save(run / "roundup-4v1.zip")
    with pytest.raises(ValueError, match=r"1 checkpoint\(s\) from 150 agent-steps on \(it has \[100, 200\]\)"):
        average_actor(run, algo_name, "roundup-4v1", 150)
    path = average_actor(run, algo_name, "roundup-4v1", 100)
    assert path == averaged_model_path(run, "roundup-4v1", 100)
    averaged = algo.load(path)
    floating = [name for name, value in first.items() if value.is_floating_point()]
    assert floating
    for name, value in averaged.actor.state_dict().items():
        expected = first[name] + 0.5 if name in floating and name in dict(model.actor.named_parameters()) else first[name]
        assert th.allclose(value, expected, atol=1e-6), name
        if averaged.actor_target is not None:
            assert th.equal(averaged.actor_target.state_dict()[name], value), name
    stamp = path.stat().st_mtime_ns
    assert (
        average_actor(run, algo_name, "roundup-4v1", 100) == path and path.stat().st_mtime_ns == stamp
    )  # kept, not rewritten
    with pytest.raises(ValueError, match="no final model"):
        average_actor(tmp_path / "elsewhere", algo_name, "roundup-4v1", 100)


def test_the_card_and_benchmark_row_of_a_stage_2_model_count_its_first_stage(tmp_path, monkeypatch):
    first = tmp_path / "gcmsa" / "roundup-4v1_1"
    (first / "roundup-4v1").mkdir(parents=True)
    (first / "roundup-4v1" / "args.yml").write_text(yaml.safe_dump({"env": "roundup-4v1", "n_timesteps": 400_000, "seed": 2}))
    (first / "roundup-4v1" / "sessions.yml").write_text(yaml.safe_dump([{"wall_seconds": 600.0}, {"wall_seconds": 300.0}]))
    summary = {
        "algo": "gcmsa",
        "env": "roundup-6v2",
        "seed": 3_000_000,
        "episodes": 100,
        "success_rate": 0.9,
        "success_ci95": (0.8, 0.95),
        "mean_team_reward": -100.0,
        "std_team_reward": 50.0,
        "mean_length": 150,
        "n_timesteps": 1_800_000,
        "wall_seconds": 5400.0,
        "machine": "a machine",
        "source": "roundup-6v2_1/roundup-6v2.zip",
        "init_actor": _first_stage(first / "roundup-4v1.zip"),
    }
    config = {"args": {"seed": 2, "torch_threads": 1}, "hyperparams": {"policy": "MlpPolicy"}}
    card = model_card({**summary, "commands": "sb3-roundup train ...", "chosen": "the only seed"}, config)
    assert (
        f"| actor started from | `{first / 'roundup-4v1.zip'}` (400,000 agent-steps on roundup-4v1, seed 2, 15.0 min); "
        "the critic started fresh (`--init-actor`) |" in card
    )
    monkeypatch.setattr(shipped, "shipped_models", lambda: [("gcmsa", "roundup-6v2")])
    monkeypatch.setattr(shipped, "shipped_evaluation", lambda algo, env_id: summary)
    row = shipped.write_benchmark(tmp_path / "benchmark.md").read_text().splitlines()[-1]
    assert "| 100 validation | not scored |" in row  # the card's set, and no test score
    assert row.endswith("| 1,800,000 + 400,000 on roundup-4v1 | 105.0 |")  # steps and minutes of both stages

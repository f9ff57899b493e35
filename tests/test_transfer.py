"""The curriculum across presets: an actor carried over from another preset (``--init-actor``), a
critic that learns alone for a while under it (``critic_warmup``), and how ``compare`` budgets
and finds the two stages."""

from collections import defaultdict

import numpy as np
import pytest
import torch as th
import torch.nn.functional as F
import yaml

from sb3_roundup import GCMSA, MADDPG, make_vec_env
from sb3_roundup.env.observation import ObservationLayout
from sb3_roundup.policies.gcmsa import GCMSAActor
from sb3_roundup.zoo import shipped
from sb3_roundup.zoo.averaging import average_actor, averaged_model_path
from sb3_roundup.zoo.compare import finished_run
from sb3_roundup.zoo.curriculum import CURRICULA, Curriculum, stage_budgets
from sb3_roundup.zoo.hyperparams import build_experiment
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


def test_nearest_target_only_acts_as_if_the_farther_targets_were_unknown(tmp_path):
    _, path = saved(GCMSA, "roundup-4v1", tmp_path)
    env = make_vec_env("roundup-6v2", n_envs=2, seed=0, max_steps=20)
    plain = GCMSA("MlpPolicy", env, seed=1, **SHORT)
    nearest = GCMSA("MlpPolicy", env, seed=1, policy_kwargs=dict(nearest_target_only=True), **SHORT)
    transfer_actor(plain, path)
    transfer_actor(nearest, path)  # the option changes no weight: a one-target actor carries over
    layout = plain.obs_layout
    known, distance = layout.field_index("targets", "known"), layout.field_index("targets", "distance")
    obs = th.as_tensor(env.reset()).reshape(2, 6, -1).clone()
    targets = layout.targets.take(obs)  # a view into obs
    targets[..., 0] = th.tensor([0.10, -0.05])  # both targets known, the second nearer to every UAV
    targets[..., distance] = th.tensor([0.10, 0.05])
    targets[..., known] = 1.0
    targets[1, :, 1, known] = 0.0  # arena 1: the second target unknown, so the first is the nearest known
    hidden = obs.clone()
    layout.targets.take(hidden)[0, :, 0] = 0.0  # arena 0 without its farther target
    with th.no_grad():
        got = nearest.actor(obs, extras=False).actions
        np.testing.assert_array_equal(got.numpy(), plain.actor(hidden, extras=False).actions.numpy())
        assert not th.allclose(got[0], plain.actor(obs, extras=False).actions[0])
    # With one target the option changes nothing.
    one_target = make_vec_env("roundup-4v1", n_envs=2, seed=0)
    one = GCMSA("MlpPolicy", one_target, policy_kwargs=dict(nearest_target_only=True), **SHORT)
    assert one.actor.nearest_target_only is False


def test_length_scale_shows_the_actor_its_lengths_in_a_smaller_arenas_units(tmp_path):
    _, path = saved(GCMSA, "roundup-4v1", tmp_path)
    env = make_vec_env("roundup-6v2", n_envs=2, seed=0, max_steps=20)
    plain = GCMSA("MlpPolicy", env, seed=1, **SHORT)
    scaled = GCMSA("MlpPolicy", env, seed=1, policy_kwargs=dict(length_scale=1.6, nearest_target_only=True), **SHORT)
    transfer_actor(plain, path)
    transfer_actor(scaled, path)  # no weight of its own either
    layout = plain.obs_layout
    obs = th.as_tensor(env.reset()).reshape(2, 6, -1).clone()
    layout.targets.take(obs)[..., layout.field_index("targets", "known")] = 1.0  # both targets known
    # By hand: every length field of the layout 1.6 times larger, clipped to [-1, 1]; the rest as it was.
    lengths = {"walls": ["west", "east", "south", "north"], "targets": ["dx", "dy", "distance"]}
    lengths |= {"teammates": ["dx", "dy", "distance"], "obstacles": ["dx", "dy", "surface_distance", "radius"]}
    seen = obs.clone()
    for block, fields in lengths.items():
        columns = [layout.field_index(block, field) for field in fields]
        tokens = getattr(layout, block).take(seen)
        tokens[..., columns] = (tokens[..., columns] * 1.6).clamp(-1.0, 1.0)
    assert (seen.abs() == 1.0).any() and not th.equal(seen, obs)  # something was scaled, something clipped
    nearest = GCMSA("MlpPolicy", env, seed=1, policy_kwargs=dict(nearest_target_only=True), **SHORT)
    transfer_actor(nearest, path)
    with th.no_grad():
        np.testing.assert_allclose(
            scaled.actor(obs, extras=False).actions.numpy(), nearest.actor(seen, extras=False).actions.numpy(), atol=1e-6
        )
        assert not th.allclose(scaled.actor(obs, extras=False).actions, plain.actor(obs, extras=False).actions)
    saved_path = tmp_path / "scaled.zip"
    scaled.save(saved_path)
    assert GCMSA.load(saved_path).actor.length_scale == 1.6
    with pytest.raises(ValueError, match="length_scale=0.0 is invalid: must be > 0"):
        GCMSA("MlpPolicy", env, policy_kwargs=dict(length_scale=0.0), **SHORT)


def test_nearest_teammates_acts_as_if_only_the_nearest_teammates_were_there(tmp_path):
    _, path = saved(GCMSA, "roundup-4v1", tmp_path)
    env = make_vec_env("roundup-6v2", n_envs=2, seed=0, max_steps=20)
    three = GCMSA("MlpPolicy", env, seed=1, policy_kwargs=dict(nearest_teammates=3), **SHORT)
    transfer_actor(three, path)  # no weight of its own
    layout = three.obs_layout
    obs = th.as_tensor(env.reset()).reshape(12, -1).clone()
    distance = layout.field_index("teammates", "distance")
    mates = layout.teammates.take(obs)  # a view: (12, 5, 5)
    mates[:, :, distance] = th.tensor([0.30, 0.05, 0.20, 0.10, 0.40])  # nearest: teammates 1, 3, 2
    # By hand: the same weights on a 4-UAV layout that holds only those three teammates.
    small = ObservationLayout.build(4, 2, layout.obstacles.count)
    kept = [layout.own, layout.walls, layout.targets]
    parts = [obs[..., block.start : block.stop] for block in kept]
    parts += [mates[:, [1, 2, 3]].reshape(12, -1), obs[..., layout.obstacles.start : layout.obstacles.stop]]
    p = three.policy
    reference = GCMSAActor(small, 1, p.embed_dim, p.n_heads, p.net_arch, p.latent_dim)
    reference.load_state_dict(three.actor.state_dict())
    with th.no_grad():
        got = three.actor(obs, extras=False).actions
        np.testing.assert_allclose(got.numpy(), reference(th.cat(parts, dim=-1), extras=False).actions.numpy(), atol=1e-6)
        moved = obs.clone()
        layout.teammates.take(moved)[:, 4, :2] = -0.5  # a teammate left out, moved but still the farthest
        np.testing.assert_array_equal(three.actor(moved, extras=False).actions.numpy(), got.numpy())
        layout.teammates.take(moved)[:, 4, distance] = 0.01  # now the nearest: it is seen
        assert not th.allclose(three.actor(moved, extras=False).actions, got)
    three.save(tmp_path / "three.zip")
    assert GCMSA.load(tmp_path / "three.zip").actor.nearest_teammates == 3
    # As many as there are, or more: every teammate is seen, as without the option.
    assert GCMSA("MlpPolicy", env, policy_kwargs=dict(nearest_teammates=5), **SHORT).actor.nearest_teammates is None
    with pytest.raises(ValueError, match=r"nearest_teammates=0 is invalid: must be None \(all\) or an integer >= 1"):
        GCMSA("MlpPolicy", env, policy_kwargs=dict(nearest_teammates=0), **SHORT)


def test_pursuit_capacity_sends_a_uav_with_enough_teammates_nearer_the_target_searching(tmp_path):
    _, path = saved(GCMSA, "roundup-4v1", tmp_path)
    env = make_vec_env("roundup-6v2", n_envs=2, seed=0, max_steps=20)
    plain = GCMSA("MlpPolicy", env, seed=1, **SHORT)
    capped = GCMSA("MlpPolicy", env, seed=1, policy_kwargs=dict(pursuit_capacity=4), **SHORT)
    transfer_actor(plain, path)
    transfer_actor(capped, path)  # no weight of its own
    layout = plain.obs_layout
    known, caught = layout.field_index("targets", "known"), layout.field_index("targets", "caught")
    obs = th.as_tensor(env.reset()).reshape(12, -1).clone()
    targets, mates = layout.targets.take(obs), layout.teammates.take(obs)  # views: (12, 2, 7), (12, 5, 5)
    targets[:] = 0.0  # the second target still to be found: neither known nor caught
    targets[:, 0, :3] = th.tensor([0.20, 0.0, 0.20 / 2**0.5])  # the first known, 0.2 east of every UAV
    targets[:, 0, known] = 1.0
    # Four teammates nearer to it than this UAV is (0.02-0.1 away from it), one farther (0.5).
    mates[:, :, :2] = th.tensor([[0.20, 0.02], [0.18, 0.0], [0.25, 0.05], [0.10, 0.0], [-0.30, 0.0]])
    unknown = obs.clone()
    layout.targets.take(unknown)[:, 0] = 0.0  # the first target unknown too: nothing to pursue
    with th.no_grad():
        np.testing.assert_allclose(
            capped.actor(obs, extras=False).actions, plain.actor(unknown, extras=False).actions, atol=1e-6
        )
        assert not th.allclose(plain.actor(obs, extras=False).actions, plain.actor(unknown, extras=False).actions)
        three_nearer = obs.clone()
        layout.teammates.take(three_nearer)[:, 3, :2] = th.tensor([-0.10, 0.0])  # 0.3 away: now three are nearer
        np.testing.assert_allclose(
            capped.actor(three_nearer, extras=False).actions, plain.actor(three_nearer, extras=False).actions, atol=1e-6
        )
        found = obs.clone()
        layout.targets.take(found)[:, 1, caught] = 1.0  # the second target caught: nothing left to find
        np.testing.assert_allclose(
            capped.actor(found, extras=False).actions, plain.actor(found, extras=False).actions, atol=1e-6
        )
    capped.save(tmp_path / "capped.zip")
    assert GCMSA.load(tmp_path / "capped.zip").actor.pursuit_capacity == 4
    # With one target there is nothing to find once it is known: the option changes nothing.
    one = GCMSA("MlpPolicy", make_vec_env("roundup-4v1", n_envs=2, seed=0), policy_kwargs=dict(pursuit_capacity=2), **SHORT)
    assert one.actor.pursuit_capacity is None
    with pytest.raises(ValueError, match=r"pursuit_capacity=0 is invalid: must be None \(no limit\) or an integer >= 1"):
        GCMSA("MlpPolicy", env, policy_kwargs=dict(pursuit_capacity=0), **SHORT)


def test_an_actor_that_does_not_fit_is_refused_with_the_reason(tmp_path):
    _, path = saved(MADDPG, "roundup-4v1", tmp_path)
    other_layout = MADDPG("MlpPolicy", make_vec_env("roundup-6v2", n_envs=2, seed=0), **SHORT)
    with pytest.raises(ValueError, match=r"do not fit this run's actor \(net\.0\.0\.weight"):
        transfer_actor(other_layout, path)
    _, gcmsa_path = saved(GCMSA, "roundup-4v1", tmp_path)
    other_heads = GCMSA("MlpPolicy", make_vec_env("roundup-6v2", n_envs=2, seed=0), policy_kwargs=dict(n_heads=2), **SHORT)
    with pytest.raises(ValueError, match=r"n_heads=4 \(this run: 2\)"):
        transfer_actor(other_heads, gcmsa_path)
    with pytest.raises(ValueError, match="cannot be loaded as GCMSA"):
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


def test_init_actor_and_trained_agent_exclude_each_other():
    with pytest.raises(ValueError, match="--init-actor and --trained-agent exclude each other"):
        TrainArgs(algo="gcmsa", env="roundup-6v2", init_actor="a.zip", trained_agent="b.zip")


def test_only_a_run_with_an_actor_to_start_from_may_train_nothing():
    with pytest.raises(ValueError, match=r"--n-timesteps=0 is invalid: must be >= 1, or 0 with --init-actor"):
        TrainArgs(algo="gcmsa", env="roundup-6v2", n_timesteps=0)
    with pytest.raises(ValueError, match=r"--n-timesteps=-5 is invalid"):
        TrainArgs(algo="gcmsa", env="roundup-6v2", n_timesteps=-5, init_actor="a.zip")


def test_a_zero_shot_curriculum_evaluates_stage_ones_actor_on_the_preset_untrained(tmp_path, monkeypatch):
    from sb3_roundup.zoo.compare import compare

    options = "dict(nearest_target_only=True, length_scale=1.6)"
    zero_shot = Curriculum("gcmsa", "roundup-4v1", 1.0, 0, hyperparams={"policy_kwargs": options})
    monkeypatch.setitem(CURRICULA, "zero-shot", zero_shot)
    assert stage_budgets(CURRICULA["gcmsa-zero-shot-scaled"], "roundup-8v2") == (1_600_000, 0)  # 4v1's whole recipe
    # A held-out record without the model does not make a stage 1: a later stage needs its actor.
    kept = tmp_path / "gcmsa" / "roundup-4v1_1"
    (kept / "roundup-4v1").mkdir(parents=True)
    (kept / "heldout.json").write_text("{}")
    stored = {"seed": 0, "n_timesteps": 1600, "hyperparams": {}, "env_kwargs": {}, "trained_agent": None}
    (kept / "roundup-4v1" / "args.yml").write_text(yaml.safe_dump(stored))
    # 2 episodes of roundup-6v2: both on roundup-4v1 (1,600 agent-steps), none on the preset.
    _, results = compare(["zero-shot"], "roundup-6v2", 1, 2400, tmp_path, n_episodes=2, verbose=0)
    first, second = tmp_path / "gcmsa" / "roundup-4v1_2", tmp_path / "gcmsa" / "roundup-6v2_1"
    assert results[0].runs == [str(second)]
    args = yaml.safe_load((second / "roundup-6v2" / "args.yml").read_text())
    assert args["n_timesteps"] == 0 and args["init_actor"] == str(first / "roundup-4v1.zip")
    source = GCMSA.load(first / "roundup-4v1.zip")
    target = GCMSA.load(second / "roundup-6v2.zip")
    assert target.num_timesteps == 0 and target.policy.length_scale == 1.6 and target.policy.nearest_target_only
    for key, value in source.actor.state_dict().items():
        assert th.equal(target.actor.state_dict()[key], value), key
    assert list(results[0].curves[0]["timesteps"]) == [0]  # evaluated once, as transferred


def test_an_averaged_zero_shot_curriculum_starts_from_the_mean_of_stage_ones_second_half(tmp_path, monkeypatch):
    from sb3_roundup.zoo.compare import compare

    averaged = Curriculum("gcmsa", "roundup-4v1", 1.0, 0, average_from=0.5)
    monkeypatch.setitem(CURRICULA, "zero-shot-averaged", averaged)
    _, results = compare(["zero-shot-averaged"], "roundup-6v2", 1, 2400, tmp_path, n_episodes=2, verbose=0)
    first, second = tmp_path / "gcmsa" / "roundup-4v1_1", tmp_path / "gcmsa" / "roundup-6v2_1"
    kept = sorted(int(path.name.split("_")[2]) for path in (first / "checkpoints").glob("rl_model_*_steps.zip"))
    assert kept[-1] == 1600 and len(kept) >= 8  # checkpoints every 1/16 of stage 1's 1,600 agent-steps
    args = yaml.safe_load((second / "roundup-6v2" / "args.yml").read_text())
    assert args["init_actor"] == str(averaged_model_path(first, "roundup-4v1", 800))
    actors = [GCMSA.load(first / "checkpoints" / f"rl_model_{steps}_steps.zip").actor for steps in kept if steps >= 800]
    target = GCMSA.load(second / "roundup-6v2.zip").actor.state_dict()
    for name, _ in actors[0].named_parameters():
        mean = th.stack([dict(actor.named_parameters())[name].detach() for actor in actors]).mean(dim=0)
        assert th.allclose(target[name], mean, atol=1e-6), name
    assert results[0].runs == [str(second)]


def test_compare_redoes_a_curriculum_from_its_records_once_stage_ones_model_is_gone(tmp_path, monkeypatch):
    import json

    import sb3_roundup.zoo.compare as compare_module
    from sb3_roundup.evaluation import HELDOUT_SEED

    averaged = Curriculum("gcmsa", "roundup-4v1", 1.0, 0, average_from=0.5)
    monkeypatch.setitem(CURRICULA, "zero-shot-averaged", averaged)

    def run(name, env_id, n_timesteps, **args):  # a run folder as results/ keeps it: no model, no checkpoints
        folder = tmp_path / "gcmsa" / name
        (folder / env_id).mkdir(parents=True)
        stored = {"seed": 0, "n_timesteps": n_timesteps, "hyperparams": {}, "env_kwargs": {}, "trained_agent": None}
        (folder / env_id / "args.yml").write_text(yaml.safe_dump(stored | args))
        np.savez(folder / "evaluations.npz", timesteps=[0], successes=[[1.0, 0.0]], team_rewards=[[-1.0, -5.0]])
        return folder

    def record(folder, success):
        record = {"episodes": 2, "seed": HELDOUT_SEED, "success_rate": success, "team_reward": -3.0}
        (folder / "heldout.json").write_text(json.dumps(record))

    other = run("roundup-4v1_1", "roundup-4v1", 1600)  # finished too, but no stage 2 started from it
    first = run("roundup-4v1_2", "roundup-4v1", 1600)
    init_actor = str(averaged_model_path(first, "roundup-4v1", 800))
    stage_two = averaged.stage_two_hyperparams()
    record(run("roundup-6v2_1", "roundup-6v2", 0, hyperparams=stage_two, init_actor=init_actor), 0.5)
    elsewhere = str(averaged_model_path(other, "roundup-4v1", 1200))  # another window: not this curriculum's
    record(run("roundup-6v2_2", "roundup-6v2", 0, hyperparams=stage_two, init_actor=elsewhere), 1.0)
    monkeypatch.setattr(compare_module, "train", lambda *args, **kwargs: pytest.fail("nothing should train"))

    _, results = compare_module.compare(["zero-shot-averaged"], "roundup-6v2", 1, 2400, tmp_path, n_episodes=2, verbose=0)
    assert results[0].runs == [str(tmp_path / "gcmsa" / "roundup-6v2_1")] and results[0].success == [0.5]
    with pytest.raises(ValueError, match="keeps='all' is invalid"):
        next(compare_module.finished_runs(tmp_path, "gcmsa", "roundup-4v1", 0, 1600, keeps="all"))


def test_a_curriculum_keeps_the_presets_budget_in_episodes():
    curriculum = CURRICULA["gcmsa-curriculum"]
    # 2000 episodes: 500 of 200 steps x 4 UAVs on roundup-4v1, then 1500 of 200 x 6 (or x 8).
    assert stage_budgets(curriculum, "roundup-6v2") == (400_000, 1_800_000)
    assert stage_budgets(curriculum, "roundup-8v2") == (400_000, 2_400_000)
    # Stage 2 anchors the transferred actor, so collapsed runs without the anchor are never reused.
    assert curriculum.stage_two_hyperparams() == {"critic_warmup": 6000, "actor_anchor": 5.0}


def test_compare_reuses_a_stage_2_run_only_with_the_same_stage_1_actor(tmp_path):
    def run(name, env_id, n_timesteps, **args):
        folder = tmp_path / "gcmsa" / name
        (folder / env_id).mkdir(parents=True)
        (folder / f"{env_id}.zip").write_bytes(b"")
        stored = {"seed": 0, "n_timesteps": n_timesteps, "hyperparams": {}, "env_kwargs": {}, "trained_agent": None}
        (folder / env_id / "args.yml").write_text(yaml.safe_dump(stored | args))
        return folder

    first = run("roundup-4v1_1", "roundup-4v1", 400_000)
    warmup = {"critic_warmup": 6000}
    plain = run("roundup-6v2_1", "roundup-6v2", 1_800_000, hyperparams=warmup)
    staged = run("roundup-6v2_2", "roundup-6v2", 1_800_000, hyperparams=warmup, init_actor=str(first / "roundup-4v1.zip"))
    assert finished_run(tmp_path, "gcmsa", "roundup-6v2", 0, 1_800_000, warmup) == plain
    assert finished_run(tmp_path, "gcmsa", "roundup-6v2", 0, 1_800_000, warmup, first / "roundup-4v1.zip") == staged
    assert finished_run(tmp_path, "gcmsa", "roundup-6v2", 0, 1_800_000, warmup, tmp_path / "other.zip") is None


def test_compare_reuses_the_first_run_by_number_and_for_averaging_one_with_its_checkpoints(tmp_path):
    def run(number, checkpoints=()):
        folder = tmp_path / "gcmsa" / f"roundup-4v1_{number}"
        (folder / "roundup-4v1").mkdir(parents=True)
        (folder / "roundup-4v1.zip").write_bytes(b"")
        stored = {"seed": 0, "n_timesteps": 1_600_000, "hyperparams": {}, "env_kwargs": {}, "trained_agent": None}
        (folder / "roundup-4v1" / "args.yml").write_text(yaml.safe_dump(stored))
        (folder / "checkpoints").mkdir()
        for steps in checkpoints:
            (folder / "checkpoints" / f"rl_model_{steps}_steps.zip").write_bytes(b"")
        return folder

    second, tenth = run(2, checkpoints=[800_000]), run(10, checkpoints=[800_000, 1_600_000])
    assert finished_run(tmp_path, "gcmsa", "roundup-4v1", 0, 1_600_000, with_model=True) == second  # not "_10" < "_2"
    assert finished_run(tmp_path, "gcmsa", "roundup-4v1", 0, 1_600_000, with_model=True, checkpoints_after=800_000) == tenth
    assert finished_run(tmp_path, "gcmsa", "roundup-4v1", 0, 1_600_000, checkpoints_after=1_000_000) is None


def test_the_averaged_actor_is_the_mean_of_the_checkpoints_actors(tmp_path):
    model, _ = saved(GCMSA, "roundup-4v1", tmp_path)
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
        average_actor(run, "gcmsa", "roundup-4v1", 150)
    path = average_actor(run, "gcmsa", "roundup-4v1", 100)
    assert path == averaged_model_path(run, "roundup-4v1", 100)
    averaged = GCMSA.load(path)
    floating = [name for name, value in first.items() if value.is_floating_point()]
    assert floating
    for name, value in averaged.actor.state_dict().items():
        expected = first[name] + 0.5 if name in floating and name in dict(model.actor.named_parameters()) else first[name]
        assert th.allclose(value, expected, atol=1e-6), name
        assert th.equal(averaged.actor_target.state_dict()[name], value), name
    stamp = path.stat().st_mtime_ns
    assert average_actor(run, "gcmsa", "roundup-4v1", 100) == path and path.stat().st_mtime_ns == stamp  # kept, not rewritten
    with pytest.raises(ValueError, match="no final model"):
        average_actor(tmp_path / "elsewhere", "gcmsa", "roundup-4v1", 100)
    with pytest.raises(ValueError, match=r"average_from=1\.0 is invalid"):
        Curriculum("gcmsa", "roundup-4v1", 1.0, 0, average_from=1.0)


def test_a_rehearsal_adds_a_stage_in_the_same_budget_of_episodes():
    curriculum = Curriculum(
        "gcmsa",
        "roundup-4v1",
        0.25,
        3000,
        1.0,
        10_000,
        rehearsal={"arena_size": 2500.0},
        rehearsal_share=0.25,
        hyperparams={"learning_rate": 5e-4},
    )
    # 2000 episodes: 500 on roundup-4v1, 500 on the preset in a 2.5 km arena, 1000 on the preset.
    assert stage_budgets(curriculum, "roundup-6v2") == (400_000, 600_000, 1_200_000)
    assert stage_budgets(curriculum, "roundup-8v2") == (400_000, 800_000, 1_600_000)
    assert curriculum.stage_two_hyperparams() == {
        "critic_warmup": 3000,
        "actor_anchor": 1.0,
        "actor_anchor_steps": 10_000,
        "learning_rate": 5e-4,
    }


def test_shared_hyperparams_reach_every_stage_under_stage_twos_own():
    ablation = CURRICULA["gcmsa-rehearsal-no-consistency"]
    off = {"alpha": 0.0, "lambda_scd": 0.0, "beta": 0.0}
    assert ablation.stage_one_hyperparams() == off
    assert ablation.stage_two_hyperparams() == off | {"critic_warmup": 3000, "actor_anchor": 0.3}
    assert stage_budgets(ablation, "roundup-6v2") == stage_budgets(CURRICULA["gcmsa-rehearsal"], "roundup-6v2")
    assert CURRICULA["gcmsa-rehearsal"].stage_one_hyperparams() == {}  # stage 1 runs of before stay reused
    overridden = Curriculum("gcmsa", "roundup-4v1", 0.25, 0, hyperparams={"beta": 0.5}, shared_hyperparams={"beta": 0.0})
    assert overridden.stage_one_hyperparams() == {"beta": 0.0} and overridden.stage_two_hyperparams()["beta"] == 0.5


def test_the_nearest_target_curriculum_changes_the_actor_in_stage_2_only():
    curriculum = CURRICULA["gcmsa-nearest-target"]
    assert stage_budgets(curriculum, "roundup-6v2") == (400_000, 1_800_000)
    assert curriculum.stage_one_hyperparams() == {}  # plain roundup-4v1 runs, shared with the other curricula
    stage_two = curriculum.stage_two_hyperparams()
    assert stage_two["critic_warmup"] == 6000 and stage_two["actor_anchor"] == 0.3
    built = build_experiment("gcmsa", "roundup-6v2", stage_two).algo_kwargs["policy_kwargs"]
    default = build_experiment("gcmsa", "roundup-6v2").algo_kwargs["policy_kwargs"]
    assert built == default | {"nearest_target_only": True}  # the default networks, with the option
    scaled = build_experiment("gcmsa", "roundup-6v2", CURRICULA["gcmsa-nearest-target-scaled"].stage_two_hyperparams())
    assert scaled.algo_kwargs["policy_kwargs"] == built | {"length_scale": 1.6}  # 4 km read in 2.5 km units
    open_arena = CURRICULA["gcmsa-nearest-target-open"]
    assert open_arena.first_env_kwargs == {"arena_size": 4000.0}  # stage 1 in the preset's arena
    assert open_arena.stage_two_hyperparams() == stage_two and stage_budgets(open_arena, "roundup-6v2") == (400_000, 1_800_000)


def test_compare_reuses_a_rehearsal_and_its_continuation_only_with_the_same_settings(tmp_path):
    def run(name, n_timesteps, **args):
        folder = tmp_path / "gcmsa" / name
        (folder / "roundup-6v2").mkdir(parents=True)
        (folder / "roundup-6v2.zip").write_bytes(b"")
        stored = {"seed": 0, "n_timesteps": n_timesteps, "hyperparams": {}, "env_kwargs": {}, "trained_agent": None}
        (folder / "roundup-6v2" / "args.yml").write_text(yaml.safe_dump(stored | args))
        return folder

    small = {"arena_size": 2500.0}
    rehearsal = run("roundup-6v2_1", 600_000, env_kwargs=small)
    continued = run("roundup-6v2_2", 1_200_000, trained_agent=str(rehearsal / "checkpoints" / "rl_model_600000_steps.zip"))
    plain = run("roundup-6v2_3", 1_200_000)
    assert finished_run(tmp_path, "gcmsa", "roundup-6v2", 0, 600_000, env_kwargs=small) == rehearsal
    assert finished_run(tmp_path, "gcmsa", "roundup-6v2", 0, 600_000, env_kwargs={"arena_size": 3000.0}) is None
    assert finished_run(tmp_path, "gcmsa", "roundup-6v2", 0, 600_000) is None
    assert finished_run(tmp_path, "gcmsa", "roundup-6v2", 0, 1_200_000, continued_from=rehearsal) == continued
    # Interrupted (a Ctrl-C writes the model too), it is not reused until it has trained its steps.
    sessions = continued / "roundup-6v2" / "sessions.yml"
    sessions.write_text(yaml.safe_dump([{"steps_from": 600_000, "steps_to": 974_496}]))
    assert finished_run(tmp_path, "gcmsa", "roundup-6v2", 0, 1_200_000, continued_from=rehearsal) is None
    sessions.write_text(
        yaml.safe_dump([{"steps_from": 600_000, "steps_to": 974_496}, {"steps_from": 974_496, "steps_to": 1_800_000}])
    )
    assert finished_run(tmp_path, "gcmsa", "roundup-6v2", 0, 1_200_000, continued_from=rehearsal) == continued
    assert finished_run(tmp_path, "gcmsa", "roundup-6v2", 0, 1_200_000, continued_from=plain) is None
    assert finished_run(tmp_path, "gcmsa", "roundup-6v2", 0, 1_200_000) == plain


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
    card = model_card(summary, {"seed": 2, "torch_threads": 1}, "sb3-roundup train ...", "policy: MlpPolicy")
    assert (
        f"| actor started from | `{first / 'roundup-4v1.zip'}` (400,000 agent-steps on roundup-4v1, seed 2, 15.0 min); "
        "the critic started fresh (`--init-actor`) |" in card
    )
    monkeypatch.setattr(shipped, "shipped_models", lambda: [("gcmsa", "roundup-6v2")])
    monkeypatch.setattr(shipped, "shipped_evaluation", lambda algo, env_id: summary)
    row = shipped.write_benchmark(tmp_path / "benchmark.md").read_text().splitlines()[-1]
    assert row.endswith("| 1,800,000 + 400,000 on roundup-4v1 | 100 | 105.0 |")  # steps and minutes of both stages

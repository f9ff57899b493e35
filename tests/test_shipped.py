"""The shipped models: each still fits its scenario and replays its card's evaluation exactly; they load
from an installed wheel, from outside the checkout."""

import json
import subprocess
import sys
import venv
from pathlib import Path

import numpy as np
import pytest
import yaml

from sb3_roundup.env.config import make_config
from sb3_roundup.evaluation import run_episodes
from sb3_roundup.protocol import LEGACY_CARD_SEED, TEST_SEED, VALIDATION_SEED
from sb3_roundup.zoo.models import load_for_scenario, play_policy
from sb3_roundup.zoo.paths import shipped_view
from sb3_roundup.zoo.shipped import (
    load_pretrained,
    shipped_evaluation,
    shipped_model_path,
    shipped_models,
    zoo_data,
)


@pytest.mark.parametrize("algo, env_id", shipped_models())
def test_a_shipped_model_replays_its_card(algo, env_id):
    """The card's episodes, played again in one batch as the card played them (well under a second).

    On the machine that wrote the card every episode comes out the same; on another CPU the matrix
    products differ in their last bits and a few long episodes drift apart (1-3 in 100 seen), so
    the check is that nearly every episode has the card's outcome and the scores stay the card's."""
    card, view = shipped_evaluation(algo, env_id), shipped_view(algo, env_id)
    model = load_for_scenario(algo, shipped_model_path(algo, env_id), env_id, view=view)  # still fits (through its view)
    config = make_config(env_id)
    stats = run_episodes(config, play_policy(model, config, view), card["episodes"], seed=card["seed"])
    assert card["seed"] in (LEGACY_CARD_SEED, VALIDATION_SEED, TEST_SEED)
    same = stats.success == np.asarray(card["successes"])
    assert same.mean() >= 0.95, f"only {same.sum()} of {same.size} episodes have the card's outcome"
    card_reward = np.mean(card["team_rewards"])
    assert np.mean(stats.team_reward) == pytest.approx(card_reward, rel=0.05), "mean team reward moved"
    assert abs(stats.success_rate - card["success_rate"]) <= 0.05


@pytest.mark.parametrize("env_id", [env for algo, env in shipped_models() if algo == "gcmsa"])
def test_a_shipped_gcmsa_acts_on_its_goal_cognition(env_id):
    """In a trained GCMSA the cognition does work: its action is the MIP on the local cognition's
    mean, and moving the latent by the spread the cognition has across real states moves the action."""
    import torch as th

    from sb3_roundup import make_vec_env
    from sb3_roundup.env.views import ViewedVecEnv, parse_view

    model = load_pretrained("gcmsa", env_id)
    env = make_vec_env(env_id, n_envs=16, seed=5)
    view = parse_view(yaml.safe_load((zoo_data() / "models" / "gcmsa" / env_id / "config.yml").read_text()).get("view"))
    env = env if view is None else ViewedVecEnv(env, view)
    obs = env.reset()
    rng = np.random.default_rng(0)
    for _ in range(40):  # into the episode, where targets are found and chased
        obs, *_ = env.step(model.predict(obs, deterministic=True)[0] + rng.normal(0, 0.3, (env.num_envs, 1)))
    actor = model.actor.train(False)
    with th.no_grad():
        obs = th.as_tensor(obs, dtype=th.float32)
        own, _, _ = actor.encoder(obs)
        latent = actor(obs).cognition.mean
        actions = actor(obs, extras=False).actions
        assert th.allclose(actions, actor.act(own, latent), atol=1e-6)
        spread = latent.std(dim=0)
        assert spread.mean() > 1e-2, "the cognition is the same in every state"
        others = latent[th.randperm(len(latent), generator=th.Generator().manual_seed(0))]  # another state's cognition
        moved = actor.act(own, others)
    assert (moved - actions).abs().mean() > 0.05


def test_a_missing_model_names_the_shipped_ones():
    with pytest.raises(ValueError, match=r"no shipped model for ppo on roundup-3v1; shipped: "):
        load_pretrained("ppo", "roundup-3v1")
    with pytest.raises(ValueError, match=r"unknown env 'roundup-9v9'; allowed: \['roundup-3v1'"):
        load_pretrained("gcmsa", "roundup-9v9")


def test_load_pretrained_from_an_installed_wheel_outside_the_checkout(tmp_path):
    """Build the wheel, install it (no editable link) into a fresh venv that borrows this environment's
    dependencies, and load every shipped model from another directory."""
    wheels = tmp_path / "wheels"
    root = Path(__file__).parents[1]
    build = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(wheels), str(root)],
        capture_output=True,
        text=True,
    )
    assert build.returncode == 0, build.stderr
    (wheel,) = wheels.glob("sb3_roundup-*.whl")
    env = tmp_path / "venv"
    venv.create(env, with_pip=False)
    python = env / "bin" / "python"
    site = subprocess.run([python, "-c", "import site; print(site.getsitepackages()[0])"], capture_output=True, text=True)
    deps = [p for p in sys.path if p.endswith("site-packages")]
    (Path(site.stdout.strip()) / "borrowed.pth").write_text("\n".join(deps) + "\n")
    install = subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "-q", str(wheel)],
        capture_output=True,
        text=True,
    )
    assert install.returncode == 0, install.stderr
    script = """
import json, sb3_roundup
from sb3_roundup import load_pretrained
from sb3_roundup.zoo.shipped import shipped_models, zoo_data
models = shipped_models()
from sb3_roundup.zoo.recipes import load_recipes
loaded = [type(load_pretrained(a, e)).__name__ for a, e in models]
recipes = sorted(load_recipes())
where = {"file": sb3_roundup.__file__, "zoo": str(zoo_data())}
print(json.dumps({**where, "models": models, "loaded": loaded, "recipes": recipes}))
"""
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    run = subprocess.run([python, "-c", script], capture_output=True, text=True, cwd=outside)
    assert run.returncode == 0, run.stderr
    result = json.loads(run.stdout)
    assert result["file"].startswith(str(env)) and result["zoo"].startswith(str(env))  # the wheel's, not the checkout's
    assert [tuple(m) for m in result["models"]] == shipped_models()
    assert len(result["loaded"]) == len(shipped_models())
    assert "gcmsa-4v1-view" in result["recipes"]  # the recipe files are installed with the package

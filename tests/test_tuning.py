"""Optuna tuning (``sb3_roundup.zoo.tuning``): studies on the default SQLite file, shared studies with
several worker processes, pruning, storage errors, and the search spaces against the zoo's checks.

Every study here is tiny: 20-step episodes, 2 arenas, a few hundred agent-steps per trial.
"""

import math
import re
import subprocess
import sys
import textwrap

import optuna
import pytest
import yaml
from optuna.pruners import BasePruner, MedianPruner, NopPruner, SuccessiveHalvingPruner
from optuna.samplers import RandomSampler, TPESampler
from optuna.trial import TrialState

from sb3_roundup.env.vec_env import make_vec_env
from sb3_roundup.zoo.algos import ALGOS
from sb3_roundup.zoo.hyperparams import build_experiment
from sb3_roundup.zoo.tuning import (
    HYPERPARAMS_SAMPLER,
    make_pruner,
    make_sampler,
    objective_value,
    open_storage,
    optimize,
)

ENV = "roundup-3v1"
TINY_ENV = {"max_steps": 20}
#: Fixed (not tuned) in the tiny studies, so that every trial is cheap whatever the space draws.
TINY = {"n_envs": 2, "learning_starts": 100, "batch_size": 32, "train_freq": 1, "gradient_steps": 1}
BUDGET = dict(n_timesteps=240, n_evaluations=3, eval_episodes=4, env_kwargs=TINY_ENV, overrides=TINY)


def test_default_storage_study_writes_a_block_that_builds_and_reruns_exactly(tmp_path, capsys):
    study = optimize("gcmsa", ENV, n_trials=2, sampler="random", pruner="none", log_folder=tmp_path, seed=3, **BUDGET)
    folder = tmp_path / "gcmsa" / "optuna" / f"gcmsa_{ENV}"
    assert (folder / "study.db").exists() and (folder / "trials.csv").exists()
    assert [t.state for t in study.trials] == [TrialState.COMPLETE] * 2
    for trial in study.trials:
        assert sorted(trial.intermediate_values) == [1, 2, 3]  # one report per evaluation
        assert trial.value == trial.intermediate_values[3]  # the value is the last evaluation's
        assert trial.user_attrs["seed"] == 3 + trial.number
        assert 0.0 <= trial.user_attrs["success_rate"] <= 1.0
        assert trial.user_attrs["timesteps"] >= 240
        assert not {"n_envs", "batch_size", "train_freq"} & set(trial.params)  # fixed keys are not tuned
        assert {"alpha", "lambda_scd", "beta", "embed_dim", "n_heads", "learning_rate", "noise_std"} <= set(trial.params)

    text = (folder / "best.yml").read_text()
    assert text.startswith("# From Optuna study 'gcmsa_roundup-3v1'")
    assert "of 2 trials" in text and "240 agent-steps per trial" in text
    assert text in capsys.readouterr().out  # printed as well
    block = yaml.safe_load(text)[ENV]
    best = study.best_trial
    experiment = build_experiment("gcmsa", ENV, overrides=block)  # the block goes back in as it is
    assert experiment.algo_kwargs["alpha"] == best.params["alpha"]
    assert experiment.algo_kwargs["policy_kwargs"]["n_heads"] == best.params["n_heads"]
    assert experiment.n_envs == 2 and experiment.env_kwargs == TINY_ENV

    # The same seed in a fresh folder draws the same trials and trains them to the same values.
    again = optimize("gcmsa", ENV, n_trials=2, sampler="random", pruner="none", log_folder=tmp_path / "b", seed=3, **BUDGET)
    assert [t.params for t in again.trials] == [t.params for t in study.trials]
    assert [t.value for t in again.trials] == [t.value for t in study.trials]

    # Running again joins the study; another budget is refused rather than mixed in.
    with pytest.raises(ValueError, match=r"was made with n_timesteps=240; this worker brings n_timesteps=480"):
        optimize("gcmsa", ENV, n_trials=1, log_folder=tmp_path, **{**BUDGET, "n_timesteps": 480})


class AlwaysPrune(BasePruner):
    def prune(self, study, trial):
        return True


def test_pruned_trial_stops_training_after_its_first_report(tmp_path):
    study = optimize("maddpg", ENV, n_trials=1, pruner=AlwaysPrune(), log_folder=tmp_path, verbose=0, **BUDGET)
    (trial,) = study.trials
    assert trial.state == TrialState.PRUNED
    assert list(trial.intermediate_values) == [1]
    assert trial.user_attrs["timesteps"] < 240  # training stopped at the first evaluation
    assert not (tmp_path / "maddpg" / "optuna" / f"maddpg_{ENV}" / "best.yml").exists()  # nothing completed


def test_max_total_trials_caps_the_study_whatever_n_trials_says(tmp_path):
    kwargs = dict(log_folder=tmp_path, verbose=0, pruner="none", **{**BUDGET, "n_evaluations": 1})
    optimize("maddpg", ENV, n_trials=5, max_total_trials=1, **kwargs)
    study = optimize("maddpg", ENV, n_trials=5, max_total_trials=2, **kwargs)  # joins: one more
    assert len(study.trials) == 2


def test_enqueued_trial_runs_first_once_and_the_rest_is_sampled(tmp_path):
    kwargs = dict(log_folder=tmp_path, verbose=0, pruner="none", sampler="random", **{**BUDGET, "n_evaluations": 1})
    enqueue = [{"learning_rate": 2e-3, "noise_std": 0.187}]
    study = optimize("maddpg", ENV, n_trials=2, enqueue=enqueue, **kwargs)
    first, second = study.trials
    assert first.params["learning_rate"] == 2e-3 and first.params["noise_std"] == 0.187
    assert "gamma" in first.params  # left out of the set: sampled
    assert second.params["learning_rate"] != 2e-3
    study = optimize("maddpg", ENV, n_trials=1, enqueue=enqueue, **kwargs)  # a rerun does not repeat it
    assert [t.params["learning_rate"] for t in study.trials].count(2e-3) == 1


@pytest.mark.parametrize(
    "params, message",
    [
        ({"alpha": 0.5}, r"enqueued parameter 'alpha' is not tuned by this study: it tunes \['gamma', 'learning_rate'"),
        ({"gamma": 0.97}, r"enqueued gamma=0.97 is not one of the choices \[0.9, 0.95, 0.98, 0.99\]"),
        ({"learning_rate": 0.1}, r"enqueued learning_rate=0.1 is outside \[0.0001, 0.003\]"),
        ({"n_envs": 8}, r"enqueued parameter 'n_envs' is not tuned"),  # fixed by the overrides
    ],
)
def test_enqueued_trial_outside_the_space_is_refused_before_any_training(tmp_path, params, message):
    with pytest.raises(ValueError, match=message):
        optimize("maddpg", ENV, n_trials=1, enqueue=[params], log_folder=tmp_path, verbose=0, **BUDGET)
    assert not (tmp_path / "maddpg").exists()


def test_bad_combination_is_a_pruned_trial_not_a_crash(tmp_path):
    overrides = {**TINY, "policy_kwargs": "dict(embed_dim=30, n_heads=4)"}  # 4 heads do not divide 30
    study = optimize("gcmsa", ENV, n_trials=1, log_folder=tmp_path, verbose=0, **{**BUDGET, "overrides": overrides})
    (trial,) = study.trials
    assert trial.state == TrialState.PRUNED
    assert "n_heads=4 is invalid" in trial.user_attrs["error"]
    assert not {"embed_dim", "n_heads"} & set(trial.params)  # policy_kwargs was fixed: its sizes are not drawn


WORKER = """
import sys
from optuna.samplers import RandomSampler
from sb3_roundup.zoo.tuning import optimize
optimize("maddpg", "roundup-3v1", n_trials={n}, storage=sys.argv[1], study_name="shared", log_folder=sys.argv[2],
         sampler="random", pruner="median", n_startup_trials=1, seed=0, verbose=1, **{budget!r})
"""


@pytest.mark.parametrize("kind", ["sqlite", "journal"])
def test_two_worker_processes_share_one_study(tmp_path, kind):
    n = 2
    storage = f"sqlite:///{tmp_path / 'shared.db'}" if kind == "sqlite" else str(tmp_path / "shared.log")
    code = textwrap.dedent(WORKER.format(n=n, budget=BUDGET))
    workers = [
        subprocess.Popen(
            [sys.executable, "-c", code, storage, str(tmp_path / f"w{k}")],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        for k in range(2)
    ]
    outputs = [w.communicate(timeout=240)[0] for w in workers]
    for worker, output in zip(workers, outputs, strict=True):
        assert worker.returncode == 0, output
    study = optuna.load_study(study_name="shared", storage=open_storage(storage, tmp_path / "unused.db"))
    trials = study.trials
    assert len(trials) == 2 * n
    assert sorted(t.number for t in trials) == list(range(2 * n))  # none lost, none twice
    assert all(t.state in (TrialState.COMPLETE, TrialState.PRUNED) for t in trials)
    by_worker = [t.user_attrs["worker"].rsplit(":", 1)[1] for t in trials]
    assert sorted(by_worker) == sorted([str(w.pid) for w in workers] * n)  # each ran its own n trials
    assert len({t.user_attrs["seed"] for t in trials}) == 2 * n
    for k, output in enumerate(outputs):
        assert "study 'shared'" in output and (tmp_path / f"w{k}" / "maddpg" / "optuna" / "shared" / "trials.csv").exists()


@pytest.mark.parametrize(
    "storage",
    ["postgresql://nobody@127.0.0.1:1/none", "mysql://nobody@127.0.0.1:1/none"],
)
def test_unreachable_storage_is_one_clear_line(tmp_path, storage):
    with pytest.raises(ValueError, match=re.escape(storage)) as info:
        optimize("maddpg", ENV, n_trials=1, storage=storage, log_folder=tmp_path, **BUDGET)
    assert "\n" not in str(info.value) and info.value.__cause__ is None and info.value.__suppress_context__


def test_missing_postgres_driver_is_a_clear_error(tmp_path, monkeypatch):
    for driver in ("psycopg", "psycopg2"):
        monkeypatch.setitem(sys.modules, driver, None)  # importing it now raises ImportError
    url = "postgresql://nobody:secret@127.0.0.1:1/none"
    with pytest.raises(ValueError) as info:
        open_storage(url, tmp_path / "x.db")
    message = str(info.value)
    assert message.startswith("cannot open the Optuna storage postgresql://nobody:***@127.0.0.1:1/none: its database driver")
    assert "secret" not in message and "pip install psycopg2-binary" in message and "\n" not in message


@pytest.mark.parametrize(
    "storage, message",
    [
        ("not-a-storage", "neither a database URL"),
        ("/proc/none/x.log", "cannot open the Optuna journal file /proc/none/x.log"),
    ],
)
def test_bad_storage_names_it(tmp_path, storage, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        open_storage(storage, tmp_path / "x.db")


@pytest.mark.parametrize("algo", sorted(HYPERPARAMS_SAMPLER))
def test_every_space_draws_blocks_the_zoo_accepts(algo):
    assert set(HYPERPARAMS_SAMPLER) == set(ALGOS)
    study = optuna.create_study(sampler=RandomSampler(seed=0), direction="maximize")
    for k in range(8):
        trial = study.ask()
        params = HYPERPARAMS_SAMPLER[algo](trial)
        experiment = build_experiment(algo, ENV, overrides=params)  # every key is the algorithm's or the zoo's
        assert experiment.n_envs in (4, 8, 16, 32)
        if k == 0:  # and the networks build
            env = make_vec_env(ENV, n_envs=experiment.n_envs, seed=0)
            ALGOS[algo](experiment.policy, env, device="cpu", **experiment.algo_kwargs)
        if algo == "gcmsa":
            kwargs = experiment.algo_kwargs["policy_kwargs"]
            assert kwargs["embed_dim"] % kwargs["n_heads"] == 0
        study.tell(trial, 0.0)


def test_baselines_share_gcmsa_space_where_it_applies():
    draw = {a: set(HYPERPARAMS_SAMPLER[a](optuna.trial.FixedTrial(_fixed_params(a)))) for a in HYPERPARAMS_SAMPLER}
    shared = {"n_envs", "learning_rate", "batch_size", "gamma", "train_freq", "gradient_steps", "policy_kwargs"}
    assert draw["gcmsa"] == shared | {"noise_type", "noise_std", "alpha", "lambda_scd", "beta"}
    assert draw["maddpg"] == draw["td3"] == draw["ddpg"] == shared | {"noise_type", "noise_std"}
    assert shared <= draw["sac"] and shared <= draw["tqc"]


def _fixed_params(algo):
    """The parameters a RandomSampler draws for ``algo``, as a FixedTrial takes them."""
    study = optuna.create_study(sampler=RandomSampler(seed=1))
    trial = study.ask()
    HYPERPARAMS_SAMPLER[algo](trial)
    return trial.params


def test_samplers_and_pruners_by_name():
    assert isinstance(make_sampler("tpe", 0, 5), TPESampler)
    assert isinstance(make_sampler("random", 0, 5), RandomSampler)
    median = make_pruner("median", 5, 4)
    assert isinstance(median, MedianPruner) and median._n_warmup_steps == 2  # evaluation 1 of 4 is never pruned
    assert isinstance(make_pruner("halving", 5, 4), SuccessiveHalvingPruner)
    assert isinstance(make_pruner("none", 5, 4), NopPruner)
    with pytest.raises(ValueError, match=r"sampler 'grid' is unknown; allowed: \['tpe', 'random', 'cmaes'\]"):
        make_sampler("grid", 0, 5)
    with pytest.raises(ValueError, match=r"pruner 'hyperband' is unknown; allowed: \['median', 'halving', 'none'\]"):
        make_pruner("hyperband", 5, 4)
    try:
        import cmaes  # noqa: F401
    except ImportError:
        with pytest.raises(ValueError, match="sampler 'cmaes' needs the cmaes package: pip install cmaes"):
            make_sampler("cmaes", 0, 5)
    else:
        assert make_sampler("cmaes", 0, 5) is not None


def test_team_reward_only_breaks_ties():
    n, scale = 4, 60.0
    assert objective_value(0.25, -1e9, n, scale) > objective_value(0.0, 1e9, n, scale)  # success first
    assert objective_value(0.0, -30.0, n, scale) > objective_value(0.0, -60.0, n, scale)  # then reward
    assert math.isclose(objective_value(0.5, 0.0, n, scale), 0.5 + 0.25 / n)

"""Experiments as data: the recipe files and their registry, run keys, the compare scheduler that
finds runs by key, training and scoring through a view, and the test split scored once."""

import dataclasses
import json
import shutil

import pytest
import yaml

from sb3_roundup.cli import main
from sb3_roundup.env.views import VIEWS
from sb3_roundup.zoo import recipes as recipes_module
from sb3_roundup.zoo.compare import compare
from sb3_roundup.zoo.hyperparams import build_experiment
from sb3_roundup.zoo.models import load_for_scenario
from sb3_roundup.zoo.recipes import get_recipe, load_recipe, load_recipes, recipes_folder, trained_settings
from sb3_roundup.zoo.runs import KEY_FILE, RunIndex, key_of_run, resolved_config, run_key
from sb3_roundup.zoo.schedule import Scheduler, plan
from sb3_roundup.zoo.testset import split_record_path

#: Settings that keep the machinery cheap: two arenas, a small replay buffer, updates after 100 steps.
CHEAP = {"n_envs": 2, "buffer_size": 4000, "learning_starts": 100, "batch_size": 32}


def test_every_shipped_recipe_loads_and_names_its_rows():
    known = load_recipes()
    assert {"gcmsa-no-consistency", "gcmsa-4v1-view", "gcmsa-no-consistency-4v1-view", "maddpg-4v1-view"} <= set(known)
    assert {"td3-4v1-view", "mappo-4v1-view", "scripted", "random", "gcmsa-curriculum", "gcmsa-rehearsal"} <= set(known)
    assert known["maddpg"].description == "maddpg, trained on the preset"  # a plain algorithm is a recipe
    assert known["maddpg-4v1-view"].description == "maddpg, 4v1 actor + view as-4v1"
    assert known["td3-4v1-view"].view == VIEWS["as-4v1"] and not known["scripted"].trained
    with pytest.raises(ValueError, match=r"unknown recipe 'bogus'; allowed: \[.*'gcmsa-4v1-view'"):
        get_recipe("bogus")


def test_the_4v1_view_recipes_train_4v1_for_the_presets_budget_in_episodes_alike():
    views = [get_recipe(f"{name}-4v1-view") for name in ("gcmsa", "gcmsa-no-consistency", "maddpg", "td3", "mappo")]
    for recipe in views:
        for preset in ("roundup-6v2", "roundup-8v2"):
            (stage,) = plan(recipe, preset, 0, None)
            assert (stage.env, stage.steps, stage.start) == ("roundup-4v1", 1_600_000, None)
        with pytest.raises(ValueError, match=r"is for \['roundup-6v2', 'roundup-8v2'\], not 'roundup-3v1'"):
            recipe.check_preset("roundup-3v1")
    # One view and one choice for all: the final actor or the mean from half or three quarters of stage 1 on.
    assert {r.view for r in views} == {VIEWS["as-4v1"]} and {r.average_from for r in views} <= {0.0, 0.5, 0.75}
    # The whole 8v2 budget and 6v2's give the same stage 1: one run serves both presets.
    assert plan(views[2], "roundup-6v2", 3, None)[0].key == plan(views[2], "roundup-8v2", 3, None)[0].key


def test_curricula_keep_the_presets_budget_in_episodes():
    assert get_recipe("gcmsa-curriculum").budgets("roundup-6v2") == (400_000, 1_800_000)
    assert get_recipe("gcmsa-curriculum").budgets("roundup-8v2") == (400_000, 2_400_000)
    assert get_recipe("mappo-curriculum").budgets("roundup-6v2") == (400_000, 1_800_000)
    mappo_rehearsal = get_recipe("mappo-rehearsal")
    assert mappo_rehearsal.budgets("roundup-6v2") == (400_000, 600_000, 1_200_000)
    assert [stage.start for stage in mappo_rehearsal.stages] == [None, "actor", "model"]
    assert mappo_rehearsal.stages[1].env_kwargs == {"arena_size": 2500.0}
    open_arena = get_recipe("mappo-open-arena-curriculum")
    assert open_arena.budgets("roundup-6v2") == (800_000, 1_200_000)
    assert open_arena.stages[0].env_kwargs == {"arena_size": 4000.0}
    discovery = get_recipe("mappo-curriculum-discovery")
    assert discovery.budgets("roundup-6v2") == (400_000, 1_800_000)
    assert discovery.stages[1].env_kwargs == {"reward_discovery": 5.0}
    # The same roundup-4v1 stage as mappo-curriculum: one run serves both recipes.
    curriculum = get_recipe("mappo-curriculum")
    assert plan(discovery, "roundup-6v2", 0, None)[0].key == plan(curriculum, "roundup-6v2", 0, None)[0].key
    open_search = get_recipe("mappo-open-search")
    assert open_search.budgets("roundup-6v2", 7_200_000) == (2_400_000, 3_600_000)  # three times the budget
    assert [stage.env_kwargs["reward_coverage"] for stage in open_search.stages] == [10.0, 10.0]
    # Half of either preset's episodes is the same roundup-4v1 run: one stage 1 serves both presets.
    plans = [
        plan(open_search, preset, 0, 3 * budget)[0]
        for preset, budget in (("roundup-6v2", 2_400_000), ("roundup-8v2", 3_200_000))
    ]
    assert plans[0].key == plans[1].key
    record = get_recipe("mappo-search-record")
    assert [stage.env_kwargs["observe_search"] for stage in record.stages] == [True, True]
    assert plan(record, "roundup-6v2", 0, 7_200_000)[0].key != plans[0].key  # another observation: another run
    rehearsal = get_recipe("gcmsa-rehearsal")
    assert rehearsal.budgets("roundup-6v2") == (400_000, 600_000, 1_200_000)
    assert rehearsal.stage_hyperparams(1) == {"critic_warmup": 3000, "actor_anchor": 0.3}
    ablation = get_recipe("gcmsa-rehearsal-no-consistency")
    off = {"alpha": 0.0, "lambda_scd": 0.0, "beta": 0.0}
    assert ablation.stage_hyperparams(0) == off and ablation.stage_hyperparams(1) == {**off, **rehearsal.stage_hyperparams(1)}
    assert ablation.stage_hyperparams(2) == {}  # it continues stage 2's model with what that model was saved with
    assert trained_settings("gcmsa-no-consistency") == ("gcmsa", off)
    with pytest.raises(ValueError, match="`sb3-roundup compare gcmsa-rehearsal` runs it"):
        trained_settings("gcmsa-rehearsal")


@pytest.mark.parametrize(
    "text, message",
    [
        ("description: x\nalgo: gcmsa\nbogus: 1\n", r"unknown key\(s\) \['bogus'\]; allowed: \['description'"),
        ("description: x\nalgo: nope\n", r"algo='nope' is invalid; allowed: \['ddpg', 'gcmsa'"),
        ("description: x\nalgo: gcmsa\nkind: learned\n", r"kind='learned' is invalid; allowed: \['trained', 'controller'\]"),
        ("description: x\nalgo: gcmsa\nhyperparams: {policy_kwargs: 'dict(n_heads=2)'}\n", "policy_kwargs=.*a YAML mapping"),
        (
            "description: x\nalgo: gcmsa\nhyperparams: {not_a_param: 1}\n",
            r"hyperparams: unknown hyperparameter\(s\) \['not_a_param'\]",
        ),
        (
            "description: x\nalgo: gcmsa\nview: as-9v9\n",
            r"view='as-9v9' is invalid: unknown view 'as-9v9'; allowed: \['as-4v1'\]",
        ),
        ("description: x\nalgo: gcmsa\naverage_from: 1.5\n", r"average_from=1.5 is invalid; allowed: a number in \[0, 1\)"),
        ("description: x\nalgo: gcmsa\nstages: [{env: roundup-4v1}, {start: actor}]\n", r"stages\[0\].share=None is invalid"),
        ("description: x\nalgo: gcmsa\nstages: [{share: 0.5}, {share: 0.2, start: actor}]\n", r"stages\[1\].share=0.2.*0.5"),
        (
            "description: x\nalgo: gcmsa\nstages: [{share: 0.5}, {start: copy}]\n",
            r"stages\[1\].start='copy'.*\['actor', 'model'\]",
        ),
        ("description: x\nalgo: gcmsa\nstages: [{start: actor}]\n", r"stages\[0\].start='actor' is invalid; allowed: none"),
        (
            "description: x\nalgo: gcmsa\nstages: [{env_kwargs: {n_uavs: 0}}]\n",
            r"stages\[0\].env_kwargs: .*n_uavs=0 is invalid",
        ),
        ("algo: gcmsa\n", "description=None is invalid; allowed: one line of text"),
        ("description: x\nkind: controller\nalgo: gcmsa\n", r"a controller recipe is named for its controller"),
        ("description: [x\n", "is not valid YAML"),
    ],
)
def test_a_bad_recipe_file_is_one_line_naming_the_file_and_key(tmp_path, text, message):
    path = tmp_path / "mine.yml"
    path.write_text(text)
    with pytest.raises(ValueError, match=message) as error:
        load_recipe(path)
    assert str(path) in str(error.value) and "\n" not in str(error.value)


def legacy_run(log_folder, algo, env_id, number, seed, n_timesteps, block, trained_to=None, **args):
    """A run folder as ``train`` wrote it before run keys (no key.yml): args.yml, config.yml, sessions.yml."""
    folder = log_folder / algo / f"{env_id}_{number}"
    (folder / env_id).mkdir(parents=True)
    fields = {"algo": algo, "env": env_id, "n_timesteps": n_timesteps, "seed": seed, "log_folder": str(log_folder)}
    fields |= {"hyperparams": {}, "env_kwargs": {}, "init_actor": None, "trained_agent": None, **args}
    (folder / env_id / "args.yml").write_text(yaml.safe_dump(fields))
    (folder / env_id / "config.yml").write_text(yaml.safe_dump(block))
    sessions = [{"steps_from": 0, "steps_to": n_timesteps if trained_to is None else trained_to, "wall_seconds": 1.0}]
    (folder / env_id / "sessions.yml").write_text(yaml.safe_dump(sessions))
    return folder


def test_a_run_from_before_the_key_is_found_by_the_key_its_configuration_has(tmp_path):
    recipe = get_recipe("td3-4v1-view")
    (stage,) = plan(recipe, "roundup-6v2", 1, None)
    block = dict(build_experiment("td3", "roundup-4v1").hyperparams)
    block["policy_kwargs"] = "dict(net_arch=[64, 64])"  # config.yml's string, as the file has it
    block["n_timesteps"] = 1.6e6  # and the file's budget, whatever -n said
    run = legacy_run(tmp_path, "td3", "roundup-4v1", 1, 1, 1_600_000, block)
    assert key_of_run(run) == stage.key
    assert RunIndex(tmp_path).runs("td3", "roundup-4v1", stage.key) == [run]
    # The same configuration written another way (a mapping, integers for floats) is the same key; another is not.
    as_mapping = {**block, "policy_kwargs": {"net_arch": [64, 64]}, "gamma": 0.98, "train_freq": 1.0}
    assert run_key(resolved_config("td3", "roundup-4v1", 1, 1_600_000, as_mapping)) == stage.key
    assert run_key(resolved_config("td3", "roundup-4v1", 1, 1_600_000, {**block, "gamma": 0.99})) != stage.key
    assert run_key(resolved_config("td3", "roundup-4v1", 2, 1_600_000, block)) != stage.key


def test_a_stage_is_keyed_by_the_key_of_the_run_it_starts_from_even_once_its_model_is_gone(tmp_path):
    recipe = get_recipe("gcmsa-curriculum")
    first, second = plan(recipe, "roundup-6v2", 0, None)
    one = legacy_run(tmp_path, "gcmsa", "roundup-4v1", 1, 0, 400_000, build_experiment("gcmsa", "roundup-4v1").hyperparams)
    stage_two = build_experiment("gcmsa", "roundup-6v2", recipe.stage_hyperparams(1)).hyperparams
    two = legacy_run(
        tmp_path, "gcmsa", "roundup-6v2", 1, 0, 1_800_000, stage_two, init_actor=str(one / "roundup-4v1.zip")
    )  # (the stage-1 model was never kept)
    assert (key_of_run(one), key_of_run(two)) == (first.key, second.key)
    other = legacy_run(
        tmp_path,
        "gcmsa",
        "roundup-4v1",
        2,
        0,
        400_000,
        {**dict(build_experiment("gcmsa", "roundup-4v1").hyperparams), "tau": 0.5},
    )
    moved = legacy_run(tmp_path, "gcmsa", "roundup-6v2", 2, 0, 1_800_000, stage_two, init_actor=str(other / "roundup-4v1.zip"))
    assert key_of_run(moved) != second.key  # another stage 1's actor: another run


def test_a_run_of_the_key_that_stopped_early_is_resumed_not_duplicated(tmp_path):
    recipe = dataclasses.replace(get_recipe("maddpg-4v1-view"), average_from=0.0)  # (it plays the final actor)
    block = build_experiment("maddpg", "roundup-4v1").hyperparams
    run = legacy_run(tmp_path, "maddpg", "roundup-4v1", 4, 0, 1_600_000, block, trained_to=1_228_224)
    scheduler = Scheduler(tmp_path, verbose=0)
    with pytest.raises(
        ValueError, match=rf"{run} .* at 1,228,224 of 1,600,000 agent-steps: .*`sb3-roundup train --resume {run}`"
    ):
        scheduler.scored(recipe, "roundup-6v2", 0, None, lambda scored: False)
    (run / "roundup-4v1" / "sessions.yml").write_text(yaml.safe_dump([{"steps_from": 0, "steps_to": 1_600_000}]))
    with pytest.raises(ValueError, match="finished this configuration .* but kept neither roundup-4v1.zip or a score"):
        Scheduler(tmp_path, verbose=0).scored(recipe, "roundup-6v2", 0, None, lambda scored: False)
    assert list((tmp_path / "maddpg").iterdir()) == [run]  # nothing was started


@pytest.fixture
def cheap_recipes(tmp_path, monkeypatch):
    """The shipped recipes and cheap copies of the 4v1-view ones, in a folder of the test's."""
    folder = tmp_path / "recipes"
    shutil.copytree(recipes_folder(), folder)
    for name in ("maddpg", "td3"):
        data = yaml.safe_load((folder / f"{name}-4v1-view.yml").read_text())
        data["hyperparams"], data["average_from"] = dict(CHEAP), 0.0  # the final actor, whatever the shipped one plays
        (folder / f"cheap-{name}-4v1-view.yml").write_text(yaml.safe_dump(data))
        (folder / f"cheap-{name}-4v1-averaged.yml").write_text(yaml.safe_dump({**data, "average_from": 0.5}))
    monkeypatch.setattr(recipes_module, "recipes_folder", lambda: folder)
    return folder


def test_a_4v1_view_recipe_reuses_its_4v1_run_and_makes_no_preset_run(tmp_path, cheap_recipes, monkeypatch):
    # 720 agent-steps of roundup-6v2 (0.6 of its 1200-step episodes) are 480 of roundup-4v1: stage 1's budget.
    log = tmp_path / "logs"
    kwargs = dict(seeds=1, n_timesteps=720, log_folder=log, n_episodes=2, eval_freq=240, verbose=0)
    _, results = compare(["cheap-maddpg-4v1-view", "cheap-maddpg-4v1-averaged"], "roundup-6v2", **kwargs)
    (run,) = (log / "maddpg").iterdir()  # one stage-1 run serves both, and no roundup-6v2 run exists
    assert run.name == "roundup-4v1_1" and [r.runs for r in results] == [[str(run)]] * 2
    key = yaml.safe_load((run / "roundup-4v1" / KEY_FILE).read_text())
    assert key["run_key"] == key_of_run(run) == results[0].run_keys[0] and key["config"]["view"] is None
    assert (run / "roundup-4v1_averaged_from_240.zip").exists()  # the second recipe's actor, averaged from half the run
    assert sorted(p.name for p in (run / "scores").iterdir()) == [
        "validation_roundup-6v2_as-4v1_roundup-4v1_1000000x2.json",
        "validation_roundup-6v2_as-4v1_roundup-4v1_averaged_from_240_1000000x2.json",
    ]
    assert sorted(p.name for p in run.glob("*.csv*")) == ["0.monitor.csv.gz", "0.progress.csv.gz"]  # logs gzipped
    table = (log / "compare" / "roundup-6v2_1" / "table.md").read_text()
    assert "| cheap-maddpg-4v1-view | maddpg, 4v1 actor + view as-4v1 | 1 |" in table and "1 seed, no interval" in table
    # Kept without its models (as results/ keeps runs), it is scored again from its records, never retrained.
    for model in run.glob("*.zip"):
        model.unlink()
    shutil.rmtree(run / "checkpoints")
    monkeypatch.setattr("sb3_roundup.zoo.schedule.train", lambda *a, **k: pytest.fail("nothing should train"))
    _, again = compare(["cheap-maddpg-4v1-view", "cheap-maddpg-4v1-averaged"], "roundup-6v2", **kwargs)
    assert [r.success for r in again] == [r.success for r in results]
    with pytest.raises(ValueError, match="kept neither roundup-4v1.zip or a score of it"):
        compare(["cheap-maddpg-4v1-view"], "roundup-6v2", **{**kwargs, "n_episodes": 3})  # other episodes: no record


def test_the_test_split_scores_a_finished_recipe_once_and_reads_it_back(tmp_path, cheap_recipes, monkeypatch):
    log = tmp_path / "logs"
    kwargs = dict(seeds=1, n_timesteps=720, log_folder=log, n_episodes=2, eval_freq=480, verbose=0)
    with pytest.raises(ValueError, match="the test split scores finished recipes only"):
        compare(["cheap-td3-4v1-view"], "roundup-6v2", **kwargs, split="test", test_episodes=3)
    assert not (log / "td3").exists()  # the test split never trains
    compare(["cheap-td3-4v1-view"], "roundup-6v2", **kwargs)  # validation: trains stage 1
    _, first = compare(["cheap-td3-4v1-view", "scripted"], "roundup-6v2", **kwargs, split="test", test_episodes=3)
    path = split_record_path(log, "roundup-6v2", "cheap-td3-4v1-view")
    record = json.loads(path.read_text())
    assert record["seed"] == 5_000_000 and record["episodes"] == 3 and record["n_seeds"] == 1
    assert record["interval"] is False and record["success"][1] is None  # one seed: no interval
    assert record["commit"] and record["date"] and record["seeds"][0]["run_key"] == first[0].run_keys[0]
    assert json.loads(split_record_path(log, "roundup-6v2", "scripted").read_text())["kind"] == "controller"
    monkeypatch.setattr("sb3_roundup.zoo.testset.play", lambda *a, **k: pytest.fail("the test split is scored once"))
    _, again = compare(["cheap-td3-4v1-view"], "roundup-6v2", **kwargs, split="test", test_episodes=3)
    assert again[0].success == first[0].success and json.loads(path.read_text()) == record
    with pytest.raises(ValueError, match=rf"{path} scored seeds \[0\].*a changed recipe needs a new name"):
        compare(["cheap-td3-4v1-view"], "roundup-6v2", **{**kwargs, "seeds": 2}, split="test", test_episodes=3)


def test_a_recipe_that_observes_the_searched_ground_is_scored_with_it_on_the_presets_reward(tmp_path, cheap_recipes):
    stage = {"observe_search": True, "search_cell": 1250.0, "reward_coverage": 5.0}
    recipe = {
        "description": "mappo, the searched ground observed",
        "algo": "mappo",
        "hyperparams": {"n_envs": 2, "n_steps": 8, "batch_size": 8, "n_epochs": 1},
        "stages": [{"env_kwargs": stage}],
    }
    (cheap_recipes / "cheap-mappo-search.yml").write_text(yaml.safe_dump(recipe))
    log = tmp_path / "logs"
    kwargs = dict(seeds=1, n_timesteps=96, log_folder=log, n_episodes=2, eval_freq=48, verbose=0)
    compare(["cheap-mappo-search"], "roundup-3v1", **kwargs)
    compare(["cheap-mappo-search"], "roundup-3v1", **kwargs, split="test", test_episodes=2)
    (run,) = (log / "mappo").iterdir()
    (validation,) = [json.loads(path.read_text()) for path in (run / "scores").iterdir()]
    (test,) = json.loads(split_record_path(log, "roundup-3v1", "cheap-mappo-search").read_text())["seeds"]
    # The model reads the searched ground, so it plays with it; the reward and arena are the preset's.
    assert validation["observation"] == test["observation"] == {"observe_search": True, "search_cell": 1250.0}


def test_train_through_a_view_and_evaluate_through_it(tmp_path, capsys):
    args = ["-n", "480", "-f", str(tmp_path), "--eval-freq", "240", "--eval-episodes", "2", "--verbose", "0"]
    params = ["-params", "view:as-4v1", *(f"{k}:{v}" for k, v in CHEAP.items())]
    main(["train", "maddpg", "--env", "roundup-6v2", *args, *params])
    run = tmp_path / "maddpg" / "roundup-6v2_1"
    assert yaml.safe_load((run / "roundup-6v2" / "config.yml").read_text())["view"] == "as-4v1"
    assert yaml.safe_load((run / "roundup-6v2" / KEY_FILE).read_text())["config"]["view"] == "as-4v1"
    with pytest.raises(ValueError, match="roundup-8v2 through the view 5 UAVs, 1 target has"):
        load_for_scenario("maddpg", run / "roundup-6v2.zip", "roundup-8v2", view={"n_uavs": 5, "n_targets": 1})
    assert load_for_scenario("maddpg", run / "roundup-6v2.zip", "roundup-8v2", view="as-4v1").obs_layout.targets.count == 1
    capsys.readouterr()
    main(
        [
            "evaluate",
            "maddpg",
            "--env",
            "roundup-8v2",
            "--folder",
            str(tmp_path),
            "--view",
            "as-4v1",
            "--run-env",
            "roundup-6v2",
            "-n",
            "2",
            "--json",
        ]
    )
    assert json.loads(capsys.readouterr().out)["env"] == "roundup-8v2"  # a 6v2 run's model plays 8v2 through the view
    with pytest.raises(SystemExit):
        main(["evaluate", "maddpg", "--env", "roundup-6v2", "--folder", str(tmp_path), "-n", "2"])
    assert "observation layout" in capsys.readouterr().err  # without the view it does not fit
    with pytest.raises(SystemExit):
        main(["train", "maddpg", "--env", "roundup-3v1", "-f", str(tmp_path), "-params", "view:as-4v1"])
    assert "cannot show a preset of 3 UAVs" in capsys.readouterr().err


def test_evaluate_a_4v1_run_on_a_two_target_preset_through_the_view(tmp_path, capsys):
    params = ["-params", *(f"{k}:{v}" for k, v in CHEAP.items())]
    main(
        [
            "train",
            "td3",
            "--env",
            "roundup-4v1",
            "-n",
            "240",
            "-f",
            str(tmp_path),
            "--eval-freq",
            "0",
            "--verbose",
            "0",
            *params,
        ]
    )
    capsys.readouterr()
    main(["evaluate", "td3", "--env", "roundup-6v2", "--view", "as-4v1", "--folder", str(tmp_path), "-n", "2", "--json"])
    captured = capsys.readouterr()
    assert json.loads(captured.out)["episodes"] == 2
    assert "roundup-4v1_1/roundup-4v1.zip through the view 4 UAVs, 1 target" in captured.err  # picked for the view's layout

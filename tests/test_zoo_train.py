"""``sb3-roundup train``: hyperparameter files, run folders, and runs that survive Ctrl-C and SIGKILL."""

import hashlib
import importlib.util
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from sb3_roundup import MADDPG
from sb3_roundup.algorithms.buffer_file import load_buffer
from sb3_roundup.cli import main
from sb3_roundup.zoo.hyperparams import build_experiment, parse_overrides
from sb3_roundup.zoo.models import load_for_scenario
from sb3_roundup.zoo.train import SessionRecord, TrainArgs, run_folder_for
from sb3_roundup.zoo.training_log import read_training_log

#: A short, cheap run: 20-step episodes, 2 arenas, frequent checkpoints and evaluations, and a
#: replay buffer small enough that each checkpoint's copy of it is quick to write (the default
#: million agent-steps pickle to 230 MB, every 600 steps here).
QUICK = [
    "--env-kwargs",
    '{"max_steps": 20}',
    "-params",
    "learning_starts:200",
    "n_envs:2",
    "batch_size:32",
    "buffer_size:20000",
    "--eval-episodes",
    "4",
    "--eval-freq",
    "600",
    "--save-freq",
    "600",
]


def cli(*args):
    return [sys.executable, "-m", "sb3_roundup.cli", *args]


def test_every_shipped_hyperparameter_block_builds():
    for algo in ("gcmsa", "maddpg", "td3", "sac", "ddpg", "ppo", "tqc"):
        for env_id in ("roundup-3v1", "roundup-4v1", "roundup-6v2", "roundup-8v2"):
            experiment = build_experiment(algo, env_id)
            assert experiment.n_timesteps >= 1_000_000 and experiment.n_envs >= 1


@pytest.mark.parametrize(
    "overrides, message",
    [
        ({"not_a_param": 1}, r"unknown hyperparameter\(s\) \['not_a_param'\] for maddpg; allowed: \[.*'tau'"),
        ({"learning_rate": "lin_x"}, "learning_rate='lin_x'.*lin_<number>"),
        ({"learning_rate": "abc"}, "learning_rate='abc' is invalid: must be a number or a schedule lin_<number>"),
        ({"policy_kwargs": "dict(net_arch=[64"}, "policy_kwargs=.*cannot be evaluated"),
        ({"noise_type": "pink"}, r"noise_type='pink' is unknown; allowed: \['normal', 'ornstein-uhlenbeck'\]"),
        ({"n_envs": 0}, "n_envs=0 is invalid"),
        ({"env_kwargs": {"n_uavs": 0}}, r"RoundupConfig.n_uavs=0 is invalid"),
    ],
)
def test_bad_hyperparameters_name_the_key(overrides, message):
    with pytest.raises(ValueError, match=message):
        build_experiment("maddpg", "roundup-3v1", overrides)


def test_params_overrides_and_files(tmp_path):
    assert parse_overrides(["learning_rate:0.01", "policy_kwargs:dict(net_arch=[8])", "train_freq:[1, step]"]) == {
        "learning_rate": 0.01,
        "policy_kwargs": "dict(net_arch=[8])",
        "train_freq": [1, "step"],
    }
    assert parse_overrides(["learning_rate:5e-4", "noise_type:normal"]) == {"learning_rate": 5e-4, "noise_type": "normal"}
    with pytest.raises(ValueError, match="-params 'learning_rate' is malformed"):
        parse_overrides(["learning_rate"])
    (tmp_path / "maddpg.yml").write_text("roundup-3v1: {tau: [")
    with pytest.raises(ValueError, match="maddpg.yml is not valid YAML"):
        build_experiment("maddpg", "roundup-3v1", folder=tmp_path)
    (tmp_path / "maddpg.yml").write_text("roundup-9v9: {tau: 0.1}\n")
    with pytest.raises(ValueError, match=r"unknown env id\(s\) \['roundup-9v9'\]"):
        build_experiment("maddpg", "roundup-3v1", folder=tmp_path)
    (tmp_path / "maddpg.yml").write_text("default: {tau: 0.1, n_timesteps: 500}\nroundup-3v1: {tau: 0.2}\n")
    experiment = build_experiment("maddpg", "roundup-3v1", {"gamma": 0.9}, folder=tmp_path)
    assert experiment.algo_kwargs == {"tau": 0.2, "gamma": 0.9} and experiment.n_timesteps == 500


def test_run_folders_are_numbered_and_never_reused(tmp_path):
    first = run_folder_for(tmp_path, "gcmsa", "roundup-3v1")
    (tmp_path / "gcmsa" / "roundup-3v1_7").mkdir()
    assert first.name == "roundup-3v1_1"
    assert run_folder_for(tmp_path, "gcmsa", "roundup-3v1").name == "roundup-3v1_8"


def test_bad_cli_input_is_one_line_and_a_nonzero_exit(tmp_path, capsys):
    for argv, message in [
        (["train", "maddpg", "-f", str(tmp_path), "-params", "bogus:1"], "unknown hyperparameter(s) ['bogus']"),
        (["train", "maddpg", "--resume", str(tmp_path)], "not a run folder"),
        (["train", "-f", str(tmp_path)], "train needs an algorithm (ddpg, gcmsa"),
        (["train", "maddpg", "-i", str(tmp_path / "missing.zip"), "-f", str(tmp_path)], "missing.zip does not exist"),
        (["train", "gcmsa", "--init-actor", str(tmp_path / "missing.zip"), "-f", str(tmp_path)], "missing.zip does not exist"),
        (["train", "gcmsa", "-f", str(tmp_path), "-params", "actor_anchor:5.0"], "actor_anchor=5.0 keeps the actor near"),
        (["train", "bogus"], "invalid choice: 'bogus' (choose from 'ddpg', 'gcmsa'"),
        (["evaluate", "gcmsa", "--env", "roundup-9v9"], "invalid choice: 'roundup-9v9' (choose from 'roundup-3v1'"),
    ]:
        with pytest.raises(SystemExit) as exit_info:
            main(argv)
        assert exit_info.value.code == 2
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not list(tmp_path.glob("*/roundup-3v1_*")), "a start that failed left a run folder"


def wait_for_checkpoint(folder, at_least, process, timeout=120):
    latest = folder / "checkpoints" / "latest.yml"
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert process.poll() is None, "training ended before it could be interrupted"
        if latest.exists() and yaml.safe_load(latest.read_text())["timesteps"] >= at_least:
            return
        time.sleep(0.2)
    raise AssertionError(f"no checkpoint at {at_least} agent-steps within {timeout} s")


def test_a_killed_run_resumes_in_place_without_a_seam(tmp_path):
    args = ["train", "maddpg", "-n", "3600", "-f", str(tmp_path), *QUICK]
    process = subprocess.Popen(cli(*args), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    folder = tmp_path / "maddpg" / "roundup-3v1_1"
    wait_for_checkpoint(folder, 1200, process)
    process.send_signal(signal.SIGKILL)
    process.wait()
    killed_at = yaml.safe_load((folder / "checkpoints" / "latest.yml").read_text())["timesteps"]
    assert killed_at < 3600 and not (folder / "roundup-3v1.zip").exists()
    sessions_file = folder / "roundup-3v1" / "sessions.yml"
    (killed,) = yaml.safe_load(sessions_file.read_text())  # the killed session's time, to its last checkpoint
    # (or one checkpoint further, if the kill fell between the session's record and latest.yml)
    assert killed["steps_from"] == 0 and killed["steps_to"] >= killed_at and killed["wall_seconds"] > 0

    done = subprocess.run(cli("train", "maddpg", "--resume", str(folder)), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert f"resuming {folder} at {killed_at:,}" in done.stdout

    model = MADDPG.load(folder / "roundup-3v1.zip")
    assert model.num_timesteps >= 3600
    with np.load(folder / "evaluations.npz") as evaluations:
        steps = evaluations["timesteps"]
        assert evaluations["successes"].shape == (len(steps), 4)
    assert (np.diff(steps) > 0).all() and steps[-1] == model.num_timesteps  # one curve, no repeated points
    assert (np.diff(steps)[:-1] >= 600).all() and (np.diff(steps)[:-1] < 650).all()  # evenly spaced across the kill
    first, resumed = yaml.safe_load(sessions_file.read_text())
    assert first == {**killed, "steps_to": killed_at}  # the killed session ends where the resumed one begins
    assert (resumed["steps_from"], resumed["steps_to"]) == (killed_at, model.num_timesteps)
    latest = yaml.safe_load((folder / "checkpoints" / "latest.yml").read_text())
    assert latest["timesteps"] == model.num_timesteps
    buffers = list((folder / "checkpoints").glob("*replay_buffer*"))
    assert [b.name for b in buffers] == [latest["replay_buffer"]]  # only the newest buffer is kept
    reloaded = MADDPG.load(folder / "checkpoints" / latest["model"])
    load_buffer(reloaded, folder / "checkpoints" / latest["replay_buffer"])  # (a .npz: arrays, no pickle)
    assert reloaded.replay_buffer.size() * reloaded.replay_buffer.n_envs >= 3600  # the pre-kill data carried on
    assert len((folder / "command.txt").read_text().splitlines()) == 2
    # Each session's logs, gzipped once a session ends (the killed one's with the next session's).
    assert sorted(p.name for p in folder.glob("*.csv*")) == [
        "0.monitor.csv.gz",
        "0.progress.csv.gz",
        "1.monitor.csv.gz",
        "1.progress.csv.gz",
    ]
    log = read_training_log(folder)  # the resumed session's rows follow the killed one's
    steps = log["time/total_timesteps"]
    assert steps[-1] >= 3600 and not np.isnan(log["train/td_loss"]).all()


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_ctrl_c_or_sigterm_saves_the_model_and_a_checkpoint_and_exits_with_the_signals_status(tmp_path, stop):
    args = ["train", "maddpg", "-n", "100000", "-f", str(tmp_path), *QUICK]
    # Ctrl-C as in a terminal, even where the test runs in the background (which ignores SIGINT,
    # and a child inherits that).
    process = subprocess.Popen(
        cli(*args),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    folder = tmp_path / "maddpg" / "roundup-3v1_1"
    wait_for_checkpoint(folder, 600, process)
    process.send_signal(stop)
    out, err = process.communicate(timeout=120)
    assert process.returncode == 128 + stop, err  # 130 and 143, as a shell reports a run the signal stopped
    assert "interrupted at" in out
    model = MADDPG.load(folder / "roundup-3v1.zip")
    latest = yaml.safe_load((folder / "checkpoints" / "latest.yml").read_text())
    assert latest["timesteps"] == model.num_timesteps < 100000
    assert latest["model"] == f"rl_model_{model.num_timesteps}_steps_interrupted.zip"  # not a periodic checkpoint
    assert (folder / "checkpoints" / latest["replay_buffer"]).exists()
    assert os.stat(folder / "roundup-3v1.zip").st_size > 0


def test_checkpoints_stay_on_their_grid_across_an_interrupted_session(tmp_path, monkeypatch):
    from sb3_roundup.zoo import callbacks
    from sb3_roundup.zoo.averaging import checkpoints_from

    monkeypatch.setattr(callbacks, "save_model", lambda model, path: path.write_bytes(b"model"))

    class Model:
        num_timesteps = 0

    def session() -> callbacks.ResumableCheckpoint:
        checkpoint = callbacks.ResumableCheckpoint(tmp_path / "checkpoints", 100, save_replay_buffer=False)
        checkpoint.model = Model()
        return checkpoint

    def rollout_end(checkpoint, steps: int) -> None:
        checkpoint.model.num_timesteps = checkpoint.num_timesteps = steps
        checkpoint._on_rollout_end()

    (tmp_path / "checkpoints").mkdir()
    first = session()
    for steps in (48, 96, 144, 192, 240):
        rollout_end(first, steps)
    first.model.num_timesteps = 264
    first.save(interrupted=True)  # Ctrl-C, or the end of a session
    resumed = session()
    assert resumed.last_save == 264
    for steps in (288, 312, 336, 384, 408):
        rollout_end(resumed, steps)
    assert list(checkpoints_from(tmp_path, 0)) == [144, 240, 312, 408]  # the first rollout end past each 100
    assert (tmp_path / "checkpoints" / "rl_model_264_steps_interrupted.zip").exists()  # kept, and not averaged
    assert callbacks.read_latest(tmp_path / "checkpoints")["model"] == "rl_model_408_steps.zip"


def test_a_trained_agent_continues_with_the_replay_buffer_saved_beside_it(tmp_path, capsys):
    quick = [*QUICK[:-4], "--eval-freq", "0", "--save-freq", "600"]
    main(["train", "maddpg", "-n", "1200", "-f", str(tmp_path), "--seed", "3", *quick])
    first = tmp_path / "maddpg" / "roundup-3v1_1"
    latest = yaml.safe_load((first / "checkpoints" / "latest.yml").read_text())
    checkpoint = first / "checkpoints" / latest["model"]
    again = [arg for arg in quick if arg != "buffer_size:20000"]  # the continued buffer keeps its size
    main(["train", "maddpg", "-n", "1200", "-f", str(tmp_path), "-i", str(checkpoint), *again])
    out = capsys.readouterr().out
    assert f"with its replay buffer {first / 'checkpoints' / latest['replay_buffer']}" in out
    continued = tmp_path / "maddpg" / "roundup-3v1_2"
    assert MADDPG.load(continued / "roundup-3v1.zip").num_timesteps == latest["timesteps"] + 1200
    # Killed after its first checkpoint, it resumes to the same end: 1200 steps on top of the 1200 it came with.
    steps = sorted(int(path.stem.split("_")[2]) for path in (continued / "checkpoints").glob("rl_model_*_steps.zip"))
    halfway = {"model": f"rl_model_{steps[0]}_steps.zip", "replay_buffer": None, "timesteps": steps[0]}
    assert latest["timesteps"] < steps[0] < latest["timesteps"] + 1200
    (continued / "checkpoints" / "latest.yml").write_text(yaml.safe_dump(halfway))
    main(["train", "--resume", str(continued)])  # the algorithm is the run's own
    assert f"at {steps[0]:,} of {latest['timesteps'] + 1200:,} agent-steps" in capsys.readouterr().out
    assert MADDPG.load(continued / "roundup-3v1.zip").num_timesteps == latest["timesteps"] + 1200
    # The final model has no buffer beside it: the continued run says its buffer starts empty. The
    # -params given are laid over the saved hyperparameters, except those of its networks and buffer.
    changed = [*QUICK[:2], "--eval-freq", "0", "-params", "n_envs:2", "tau:0.02", "learning_rate:1.0e-4"]
    main(["train", "maddpg", "-n", "600", "-f", str(tmp_path), "-i", str(first / "roundup-3v1.zip"), *changed])
    saved = MADDPG.load(first / "roundup-3v1.zip")
    starts = saved.num_timesteps + saved.learning_starts  # it refills learning_starts transitions first
    assert f"with an empty replay buffer: updates start at {starts:,} agent-steps" in capsys.readouterr().out
    third = MADDPG.load(tmp_path / "maddpg" / "roundup-3v1_3" / "roundup-3v1.zip")
    assert third.learning_starts == starts
    assert third.tau == 0.02 and third.learning_rate == 1e-4
    with pytest.raises(SystemExit, match="2"):
        main(["train", "maddpg", "-i", str(first / "roundup-3v1.zip"), "-f", str(tmp_path), "-params", "buffer_size:100"])
    assert "-params ['buffer_size'] cannot change a --trained-agent model" in capsys.readouterr().err


def test_evaluate_enjoy_compare_and_plot_a_trained_run(tmp_path, capsys):
    main(["train", "maddpg", "-n", "1200", "-f", str(tmp_path), "--verbose", "0", *QUICK])
    capsys.readouterr()
    main(["evaluate", "maddpg", "--folder", str(tmp_path), "-n", "5", "--json", "--env-kwargs", '{"max_steps": 20}'])
    result = json.loads(capsys.readouterr().out)
    assert result["episodes"] == 5 and 0.0 <= result["success_rate"] <= 1.0
    main(["evaluate", "maddpg", "--folder", str(tmp_path), "--load-best", "-n", "3", "--env-kwargs", '{"max_steps": 20}'])
    assert "maddpg roundup-3v1: success" in capsys.readouterr().out
    gif = tmp_path / "play.gif"
    main(["enjoy", "maddpg", "--folder", str(tmp_path), "--load-checkpoint", "600", "--gif", str(gif), "--every", "5"])
    assert gif.stat().st_size > 0
    for argv, message in [
        (["evaluate", "maddpg", "--folder", str(tmp_path), "--env", "roundup-4v1"], "no run of maddpg on roundup-4v1"),
        (["evaluate", "maddpg", "--folder", str(tmp_path), "--load-checkpoint", "7"], "has checkpoints at [600, 1200]"),
        (["evaluate", "maddpg", "--load-best"], "give its log folder with --folder"),
    ]:
        with pytest.raises(SystemExit):
            main(argv)
        assert message in capsys.readouterr().err

    (tmp_path / "bad.zip").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="bad.zip cannot be loaded as MADDPG"):
        load_for_scenario("maddpg", tmp_path / "bad.zip", "roundup-3v1")
    counts = r"layout 1 target, 2 teammates, 1 obstacle per UAV; roundup-6v2 has 2 targets, 5 teammates, 1 obstacle"
    with pytest.raises(ValueError, match=counts):
        load_for_scenario("maddpg", tmp_path / "maddpg" / "roundup-3v1_1" / "roundup-3v1.zip", "roundup-6v2")

    if importlib.util.find_spec("onnxruntime") is not None:
        onnx_file = tmp_path / "actor.onnx"
        main(["export", "maddpg", "--folder", str(tmp_path), "--onnx", str(onnx_file), "--env-kwargs", '{"max_steps": 20}'])
        assert onnx_file.stat().st_size > 0 and "wrote" in capsys.readouterr().out

    out = tmp_path / "curves.png"
    main(["plot", str(tmp_path / "maddpg" / "roundup-3v1_1"), "-o", str(out)])
    assert (tmp_path / "curves_success.png").exists() and (tmp_path / "curves_team_reward.png").exists()
    with pytest.raises(SystemExit) as stop:
        main(["plot", str(tmp_path / "maddpg" / "roundup-3v1_1"), "-o", str(out)])  # never overwritten silently
    assert stop.value.code == 2 and "pass --overwrite" in capsys.readouterr().err


def test_a_score_record_scores_its_model_by_content_not_by_file_time(tmp_path):
    from sb3_roundup.zoo.scores import current

    model = tmp_path / "roundup-3v1.zip"
    model.write_bytes(b"weights")
    record = {"model_sha256": hashlib.sha256(b"weights").hexdigest()}
    os.utime(model, (2e9, 2e9))  # a copy that made the model look newer than its record
    assert current(record, model)
    model.write_bytes(b"other weights")
    os.utime(model, (1e9, 1e9))  # a restored model that looks older than the record
    assert not current(record, model)
    model.unlink()
    assert current(record, model)  # a run kept without its model


def test_compare_plots_the_targets_rounded_up_where_there_are_two(tmp_path):
    from sb3_roundup.zoo.compare import RecipeResult, _write_figures
    from sb3_roundup.zoo.recipes import get_recipe

    def curve(caught, wall=(60.0, 120.0)):
        steps = np.array([100, 200])
        return {
            "timesteps": steps,
            "success": np.zeros(2),
            "team_reward": np.zeros(2),
            "targets_caught": np.array(caught),
            "wall_seconds": np.array(wall),
        }

    learned = RecipeResult(get_recipe("mappo"), curves=[curve([0.2, 0.9]), curve([0.1, 1.3])], curve_env="roundup-6v2")
    untimed = [curve([0.5, 1.0], wall=(np.nan, np.nan))]  # a run from before runs kept a training log
    viewed = RecipeResult(get_recipe("mappo-4v1-view"), curves=untimed, curve_env="roundup-4v1")
    for env_id, out in (("roundup-6v2", tmp_path / "two"), ("roundup-3v1", tmp_path / "one")):
        out.mkdir()
        _write_figures(out, env_id, [learned, viewed] if env_id == "roundup-6v2" else [learned])
    assert (tmp_path / "two" / "fig13_targets_caught.png").stat().st_size > 0
    assert (tmp_path / "two" / "fig13_success.png").exists() and (tmp_path / "one" / "fig13_success.png").exists()
    assert not (tmp_path / "one" / "fig13_targets_caught.png").exists()  # one target: success says it all
    assert (tmp_path / "two" / "fig13_success_wall_time.png").stat().st_size > 0  # the timed recipes only


def test_a_runs_wall_clock_adds_up_its_sessions_and_places_each_evaluation(tmp_path):
    import gzip

    from sb3_roundup.zoo.plotting import learning_curve
    from sb3_roundup.zoo.training_log import wall_clock

    header = "time/total_timesteps,time/time_elapsed,train/loss\n"
    (tmp_path / "0.progress.csv.gz").write_bytes(gzip.compress((header + "100,10,1.0\n200,20,0.5\n").encode()))
    (tmp_path / "1.progress.csv").write_text(header + "300,5,0.4\n,,0.3\n400,15,0.2\n")  # resumed: its clock restarts
    steps, seconds = wall_clock(tmp_path)
    assert steps.tolist() == [100, 200, 300, 400] and seconds.tolist() == [10, 20, 25, 35]
    np.savez(
        tmp_path / "evaluations.npz",
        timesteps=np.array([150, 400]),
        successes=np.zeros((2, 3)),
        team_rewards=np.zeros((2, 3)),
    )
    assert learning_curve(tmp_path)["wall_seconds"].tolist() == [15.0, 35.0]
    for name in ("0.progress.csv.gz", "1.progress.csv"):
        (tmp_path / name).unlink()
    assert np.isnan(learning_curve(tmp_path)["wall_seconds"]).all()  # no training log: no wall time
    with pytest.raises(ValueError, match="no <k>.progress.csv"):
        wall_clock(tmp_path)


def test_compare_trains_what_is_missing_then_reuses_it(tmp_path):
    from sb3_roundup.zoo.compare import compare
    from sb3_roundup.zoo.intervals import mean_interval
    from sb3_roundup.zoo.recipes import get_recipe
    from sb3_roundup.zoo.runs import RunIndex, key_of_run
    from sb3_roundup.zoo.schedule import plan
    from sb3_roundup.zoo.shipped import ship

    kwargs = dict(seeds=2, n_timesteps=480, log_folder=tmp_path, n_episodes=4, eval_freq=240, verbose=0)
    out, results = compare(["maddpg", "scripted"], "roundup-3v1", **kwargs)
    assert sorted(p.name for p in (tmp_path / "maddpg").iterdir()) == ["roundup-3v1_1", "roundup-3v1_2"]
    for name in ("table.md", "results.json", "fig12_team_reward.png", "fig13_success.png"):
        assert (out / name).stat().st_size > 0, name
    table = (out / "table.md").read_text()
    assert "| maddpg | maddpg, trained on the preset | 2 | 0.00 (2 seeds, no interval) |" in table
    assert "| scripted | scripted controller" in table
    assert [list(c["timesteps"]) for c in results[0].curves] == [[240, 480]] * 2  # the curve points of each seed
    # Shipping one seed of the comparison: its card lists every seed and says why this one.
    run = tmp_path / "maddpg" / "roundup-3v1_2"
    with pytest.raises(ValueError, match="ship needs --why: say how this model was chosen"):
        ship(run, n_episodes=2, zoo_folder=tmp_path / "zoo", comparison=out / "results.json")
    target = ship(run, n_episodes=2, zoo_folder=tmp_path / "zoo", comparison=out / "results.json", why="the median seed")
    card = (target / "README.md").read_text()
    assert "| 0 | roundup-3v1_1 | 0.00 |  |" in card and "| 1 | roundup-3v1_2 | 0.00 | shipped |" in card
    assert "| how it was chosen | the median seed |" in card and "4 episodes of the validation set (seeded 1000000 + k" in card
    assert "| test | not scored on the test set" in card
    # With the recipe's test record, the card's episodes are the test episodes and it gives the recipe's mean.
    _, tested = compare(["maddpg"], "roundup-3v1", **kwargs, split="test", test_episodes=6)
    record = tmp_path / "test" / "roundup-3v1" / "maddpg.json"
    target = ship(run, zoo_folder=tmp_path / "zoo", why="the median seed", test_record=record, overwrite=True)
    card = (target / "README.md").read_text()
    assert f"| test | {tested[0].success[1]:.2f} (95% Wilson interval" in card and "over 6 test episodes" in card
    assert "the recipe `maddpg`: 0.00 over its 2 seeds (no interval)" in card
    assert json.loads((target / "evaluation.json").read_text())["seed"] == 5_000_000
    with pytest.raises(ValueError, match="scored roundup-3v1, not roundup-4v1"):
        ship(run, zoo_folder=tmp_path / "zoo", why="x", test_record=record, env="roundup-4v1")
    for run in (tmp_path / "maddpg").iterdir():
        (run / "roundup-3v1.zip").unlink()  # runs kept without their models, as results/ keeps them
    again, results_again = compare(["maddpg"], "roundup-3v1", **kwargs)
    assert again != out and len(list((tmp_path / "maddpg").iterdir())) == 2  # reused, not retrained
    assert results_again[0].success == results[0].success  # the validation scores, read back

    # A variant trains as its algorithm with its overrides, and only such a run is reused for it.
    variant_out, _ = compare(["gcmsa-no-consistency"], "roundup-3v1", **{**kwargs, "seeds": 1})
    variant_run = tmp_path / "gcmsa" / "roundup-3v1_1"
    args = yaml.safe_load((variant_run / "roundup-3v1" / "args.yml").read_text())
    assert args["hyperparams"] == {"alpha": 0.0, "lambda_scd": 0.0, "beta": 0.0}
    index = RunIndex(tmp_path)
    plain = plan(get_recipe("gcmsa"), "roundup-3v1", 0, 480)[0].key
    variant = plan(get_recipe("gcmsa-no-consistency"), "roundup-3v1", 0, 480)[0].key
    assert index.runs("gcmsa", "roundup-3v1", plain) == []  # not a run of plain gcmsa
    assert index.runs("gcmsa", "roundup-3v1", variant) == [variant_run] and key_of_run(variant_run) == variant
    with pytest.raises(ValueError, match="has no run"):
        ship(variant_run, n_episodes=2, zoo_folder=tmp_path / "zoo", comparison=out / "results.json", why="x")
    # A variant's run ships with the comparison that holds it: its card lists the variant's seeds.
    shipped = ship(
        variant_run, n_episodes=2, zoo_folder=tmp_path / "zoo", comparison=variant_out / "results.json", why="the only seed"
    )
    assert "| 0 | roundup-3v1_1 |" in (shipped / "README.md").read_text()

    mean, low, high = mean_interval([0.2, 0.4, 0.9, 0.5])
    assert low < mean < high and mean == pytest.approx(0.5)
    assert mean_interval([0.3]) == (0.3, 0.3, 0.3)


def test_compare_trains_a_curriculum_with_a_rehearsal_in_three_stages_then_reuses_them(tmp_path, monkeypatch):
    import shutil

    from sb3_roundup.zoo import recipes
    from sb3_roundup.zoo.compare import compare

    folder = tmp_path / "recipes"
    shutil.copytree(recipes.recipes_folder(), folder)
    (folder / "rehearsed.yml").write_text(
        yaml.safe_dump(
            {
                "description": "a test rehearsal",
                "algo": "gcmsa",
                "hyperparams": {"beta": 0.0},
                "stages": [
                    {"env": "roundup-4v1", "share": 0.25, "env_kwargs": {"arena_size": 3000.0}},
                    {
                        "share": 0.25,
                        "start": "actor",
                        "env_kwargs": {"arena_size": 2000.0},
                        "hyperparams": {"critic_warmup": 0},
                    },
                    {"start": "model"},
                ],
            }
        )
    )
    monkeypatch.setattr(recipes, "recipes_folder", lambda: folder)
    # 4 episodes of roundup-3v1: one on roundup-4v1 in a 3 km arena, one on roundup-3v1 in a 2 km arena, two on roundup-3v1.
    kwargs = dict(seeds=1, n_timesteps=2400, log_folder=tmp_path, n_episodes=2, eval_freq=600, verbose=0)
    _, results = compare(["rehearsed"], "roundup-3v1", **kwargs)
    stage_one = tmp_path / "gcmsa" / "roundup-4v1_1"
    stage_two, stage_three = tmp_path / "gcmsa" / "roundup-3v1_1", tmp_path / "gcmsa" / "roundup-3v1_2"
    two = yaml.safe_load((stage_two / "roundup-3v1" / "args.yml").read_text())
    three = yaml.safe_load((stage_three / "roundup-3v1" / "args.yml").read_text())
    one = yaml.safe_load((stage_one / "roundup-4v1" / "args.yml").read_text())
    assert one["env_kwargs"] == {"arena_size": 3000.0}
    assert one["hyperparams"] == {"beta": 0.0} and two["hyperparams"] == {"beta": 0.0, "critic_warmup": 0}  # every stage
    assert two["env_kwargs"] == {"arena_size": 2000.0} and two["init_actor"] == str(stage_one / "roundup-4v1.zip")
    assert three["env_kwargs"] == {} and three["trained_agent"] == str(stage_two / "checkpoints" / "rl_model_600_steps.zip")
    assert results[0].runs == [str(stage_three)]
    assert load_for_scenario("gcmsa", stage_three / "roundup-3v1.zip", "roundup-3v1").num_timesteps == 600 + 1200
    _, again = compare(["rehearsed"], "roundup-3v1", **kwargs)
    assert len(list((tmp_path / "gcmsa").iterdir())) == 3 and again[0].runs == results[0].runs  # reused
    # Kept without any model or checkpoint (as results/ keeps runs), the last stage's score is read back.
    for path in [*(tmp_path / "gcmsa").glob("*/*.zip"), *(tmp_path / "gcmsa").glob("*/checkpoints")]:
        shutil.rmtree(path) if path.is_dir() else path.unlink()
    _, kept = compare(["rehearsed"], "roundup-3v1", **kwargs)
    assert kept[0].runs == results[0].runs and kept[0].success == results[0].success


def test_success_over_training_is_the_area_under_the_curve_over_its_span():
    from sb3_roundup.zoo.compare import success_over_training

    def curve(steps, success):
        return {"timesteps": np.array(steps), "success": np.array(success, dtype=float)}

    # Trapezoids: 0 -> 1 over the first 100 steps (area 50), then 1 for 200 steps (200): 250 / 300.
    assert success_over_training(curve([100, 200, 400], [0.0, 1.0, 1.0])) == pytest.approx(250 / 300)
    # Learning earlier is a larger area, for the same final success.
    assert success_over_training(curve([100, 200, 400], [1.0, 1.0, 1.0])) == 1.0
    assert success_over_training(curve([100, 200, 400], [0.0, 0.0, 1.0])) == pytest.approx(100 / 300)
    assert success_over_training(curve([100], [0.4])) == pytest.approx(0.4)


def test_gcmsa_logs_its_cognition_metrics_and_plot_draws_them(tmp_path, capsys):
    main(["train", "gcmsa", "-n", "1200", "-f", str(tmp_path), "--verbose", "0", *QUICK])
    run = tmp_path / "gcmsa" / "roundup-3v1_1"
    log = read_training_log(run)
    spread = log["train/latent_spread"][~np.isnan(log["train/latent_spread"])]
    assert len(spread) > 0 and (spread > 0).all()
    out = tmp_path / "cognition.png"
    main(["plot", str(run), "--metrics", "-o", str(out)])
    assert out.stat().st_size > 0 and f"wrote {out}" in capsys.readouterr().out
    main(["train", "maddpg", "-n", "600", "-f", str(tmp_path), "--verbose", "0", *QUICK])
    with pytest.raises(SystemExit):
        main(
            [
                "plot",
                str(tmp_path / "maddpg" / "roundup-3v1_1"),
                "--metrics",
                "train/latent_spread",
                "-o",
                str(out.with_stem("m")),
            ]
        )
    assert "logged no ['train/latent_spread']" in capsys.readouterr().err


def test_a_session_record_drops_the_sessions_a_resume_from_an_earlier_checkpoint_undoes(tmp_path):
    path = tmp_path / "sessions.yml"
    path.write_text(yaml.safe_dump([{"steps_from": 0, "steps_to": 100}, {"steps_from": 100, "steps_to": 200}]))
    record = SessionRecord(path, 100, TrainArgs("maddpg", "roundup-3v1"))  # resumed from the checkpoint at 100
    record.write(150)
    record.write(180)  # each checkpoint rewrites this session's entry
    first, this = yaml.safe_load(path.read_text())
    assert first == {"steps_from": 0, "steps_to": 100}
    assert (this["steps_from"], this["steps_to"], this["torch_threads"]) == (100, 180, 1) and this["wall_seconds"] >= 0


def test_a_session_record_ends_a_session_killed_past_its_checkpoint_where_the_resume_begins(tmp_path):
    path = tmp_path / "sessions.yml"  # killed after recording its checkpoint at 200, before latest.yml named it
    path.write_text(yaml.safe_dump([{"steps_from": 0, "steps_to": 200, "wall_seconds": 9.0}]))
    SessionRecord(path, 100, TrainArgs("maddpg", "roundup-3v1")).write(150)  # resumed from the checkpoint at 100
    first, this = yaml.safe_load(path.read_text())
    assert first == {"steps_from": 0, "steps_to": 100, "wall_seconds": 9.0}
    assert (this["steps_from"], this["steps_to"]) == (100, 150)

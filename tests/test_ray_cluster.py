"""``compare --ray`` and ``train --optimize --ray`` on a real local Ray cluster (``ray.cluster_utils.Cluster``):
two worker nodes of one CPU each, beside a head node with no CPU that holds Ray's own processes and
the driver. A compare through it gives the local table; a run whose node is killed between checkpoints
is retried on the other node and resumes without a seam, and a Ctrl-C on the driver then leaves it
resumable; a run with bad hyperparameters fails once and alone; two tuning workers share one study.
The cluster is started once for the module (the node-loss test, which takes a node away, comes
last) and shut down after it."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import optuna
import pytest
import yaml
from optuna.trial import TrialState

ray = pytest.importorskip("ray", reason="the ray extra (pip install -e '.[ray]'; part of .[dev])")

from ray.cluster_utils import Cluster  # noqa: E402

from sb3_roundup.cli import main  # noqa: E402
from sb3_roundup.zoo.compare import compare  # noqa: E402
from sb3_roundup.zoo.ray_executor import RayOptions, RunsFailed  # noqa: E402
from sb3_roundup.zoo.ray_tasks import take_over, worker_suffix  # noqa: E402
from sb3_roundup.zoo.tuning import open_storage, optimize  # noqa: E402

#: Each node's shared-memory object store: Ray's smallest (the tasks pass only small results).
OBJECT_STORE = 80 * 2**20
#: Seconds the node-loss test waits for each of its stages: an upper bound only (a passing test waits
#: as long as the stage takes), wide because starting Ray's workers on a busy 2-core machine is slow.
PATIENCE = 900
ENV = "roundup-3v1"
#: compare's tiny runs (as tests/test_zoo_train.py's): 480 agent-steps, evaluated once, on 50 episodes.
TINY_COMPARE = dict(seeds=2, n_timesteps=480, n_episodes=4, eval_freq=480, verbose=0)
TINY_TUNING = dict(
    n_timesteps=240,
    n_evaluations=3,
    eval_episodes=4,
    env_kwargs={"max_steps": 20},
    overrides={"n_envs": 2, "learning_starts": 100, "batch_size": 32, "train_freq": 1, "gradient_steps": 1},
)


@pytest.fixture(scope="module")
def cluster():
    cluster = Cluster(
        initialize_head=True,
        head_node_args={"num_cpus": 0, "object_store_memory": OBJECT_STORE, "include_dashboard": False},
    )
    try:
        for _ in range(2):
            cluster.add_node(num_cpus=1, object_store_memory=OBJECT_STORE)
        cluster.wait_for_nodes()
        # The in-process drivers share this connection (as a notebook's would), and so the warm workers of
        # one job; the command-line drivers of the last test connect on their own.
        ray.init(address=cluster.address, log_to_driver=False)
        yield cluster
    finally:
        if ray.is_initialized():
            ray.shutdown()
        cluster.shutdown()


def summary_rows(path):
    """The task rows of a driver's summary, by task name."""
    rows = {}
    for line in path.read_text().splitlines():
        cells = [cell.strip() for cell in line.strip("|").split("|")]
        if len(cells) == 8 and cells[0].startswith(("train ", "score ")):
            names = ("what", "state", "attempts", "node", "progress", "seconds", "outcome")
            rows[cells[0]] = dict(zip(names, cells[1:], strict=True))
    return rows


def test_a_compare_on_two_nodes_gives_the_local_table_and_a_bad_run_fails_once_alone(cluster, tmp_path, monkeypatch):
    from sb3_roundup.zoo import recipes

    folder = tmp_path / "recipes"
    shutil.copytree(recipes.recipes_folder(), folder)
    (folder / "bad-maddpg.yml").write_text(
        "description: maddpg with a negative learning rate\nalgo: maddpg\nhyperparams: {learning_rate: -1.0}\n"
    )
    monkeypatch.setattr(recipes, "recipes_folder", lambda: folder)

    local, _ = compare(["maddpg", "td3"], ENV, log_folder=tmp_path / "local", **TINY_COMPARE)
    left_out = r"2 cluster task\(s\) failed .* leaves out bad-maddpg seed 0, bad-maddpg seed 1"
    with pytest.raises(RunsFailed, match=left_out) as failed:
        compare(
            ["maddpg", "bad-maddpg", "td3"],
            ENV,
            log_folder=tmp_path / "cluster",
            cluster=RayOptions(cluster.address),
            **TINY_COMPARE,
        )
    assert "Invalid learning rate: -1.0" in str(failed.value)
    out = failed.value.out
    # The same table as the local compare, from the same seeds: the bad recipe's seeds are left out.
    assert (out / "table.md").read_text() == (local / "table.md").read_text()
    rows, local_rows = (json.loads((o / "results.json").read_text())["rows"] for o in (out, local))
    assert [{k: v for k, v in r.items() if k != "run_keys"} for r in rows] == [
        {k: v for k, v in r.items() if k != "run_keys"} for r in local_rows
    ]
    assert [r["run_keys"] for r in rows] == [r["run_keys"] for r in local_rows]  # the same runs, by key
    assert (out / "fig13_success.png").stat().st_size > 0
    assert sorted(p.name for p in (tmp_path / "cluster" / "maddpg").iterdir()) == ["roundup-3v1_1", "roundup-3v1_2"]

    (summary,) = (tmp_path / "cluster" / "ray").glob("compare_*.md")
    tasks = summary_rows(summary)
    trains = {name: row for name, row in tasks.items() if name.startswith("train ")}
    assert len(trains) == 6 and len(tasks) == 12
    bad = [row for row in trains.values() if row["what"].startswith("bad-maddpg")]
    assert len(bad) == 2 and all(r["state"] == "failed" and r["attempts"] == "1" for r in bad)  # once: not retried
    assert all("ValueError: Invalid learning rate: -1.0" in r["outcome"] for r in bad)
    for seed in (0, 1):
        row = tasks[f"score bad-maddpg seed {seed}"]
        assert row["state"] == "skipped" and row["outcome"].startswith("not run: train ")
    good = [row for row in tasks.values() if not row["what"].startswith("bad-maddpg")]
    assert len(good) == 8 and all(r["state"] == "finished" and r["attempts"] == "1" for r in good)
    assert len({r["node"] for r in trains.values()}) == 2  # the runs went to both nodes
    assert not list((tmp_path / "cluster" / "ray").glob("driver-*"))  # the driver's marker is gone


def test_two_tuning_workers_as_ray_tasks_run_every_trial_of_one_study_once(cluster, tmp_path, capsys):
    storage = tmp_path / "shared.log"  # an Optuna journal file, as on a shared disk
    main(
        ["train", "maddpg", "--env", ENV, "--optimize", "--storage", str(storage), "--study-name", "shared"]
        + ["--ray", cluster.address, "--n-workers", "2", "--n-trials", "2", "-f", str(tmp_path), "--verbose", "0"]
        + ["--sampler", "random", "--n-startup-trials", "1", "-n", "240", "--n-evaluations", "3", "--eval-episodes", "4"]
        + ["--env-kwargs", '{"max_steps": 20}', "-params", "n_envs:2", "learning_starts:100", "batch_size:32"]
    )
    study = optuna.load_study(study_name="shared", storage=open_storage(str(storage), tmp_path / "unused.db"))
    assert sorted(t.number for t in study.trials) == [0, 1, 2, 3]  # none lost, none twice
    assert all(t.state in (TrialState.COMPLETE, TrialState.PRUNED) for t in study.trials)
    workers = [t.user_attrs["worker"] for t in study.trials]
    assert sorted(w.rsplit("-", 1)[1] for w in workers) == ["w0", "w0", "w1", "w1"]  # each worker ran its 2 trials
    assert len(set(workers)) == 2 and len({t.user_attrs["seed"] for t in study.trials}) == 4
    trials_csv = tmp_path / "maddpg" / "optuna" / "shared" / "trials.csv"
    assert len(trials_csv.read_text().splitlines()) == 1 + 4  # written by the driver from the whole study
    (summary,) = (tmp_path / "ray").glob("tune_shared_*.md")
    assert summary.read_text().count("| finished | 1 |") == 2


def test_a_retried_tuning_worker_runs_only_what_its_dead_attempt_did_not_finish(tmp_path):
    storage = str(tmp_path / "study.log")
    kwargs = dict(algo="maddpg", env_id=ENV, storage=storage, study_name="s", log_folder=str(tmp_path), verbose=0)
    suffix = worker_suffix("d1", 0)
    optimize(**kwargs, n_trials=1, sampler="random", pruner="none", worker=f"deadhost:1{suffix}", **TINY_TUNING)
    study = optuna.load_study(study_name="s", storage=open_storage(storage, tmp_path / "unused.db"))
    running = study.ask()  # a trial the dead attempt had started
    running.set_user_attr("worker", f"deadhost:1{suffix}")
    study.ask().set_user_attr("worker", f"otherhost:2{worker_suffix('d1', 1)}")  # another worker's, still running
    assert take_over(kwargs, suffix) == 1
    states = {t.number: t.state for t in study.get_trials(deepcopy=False)}
    assert states == {0: TrialState.COMPLETE, 1: TrialState.FAIL, 2: TrialState.RUNNING}


def test_without_ray_the_package_runs_and_ray_is_named_with_its_extra(tmp_path):
    code = (
        "import sys; sys.modules['ray'] = None\n"  # as if Ray were not installed
        "import sb3_roundup, sb3_roundup.zoo.compare, sb3_roundup.zoo.tuning\n"
        "from sb3_roundup.cli import main\n"
        "main(['list'])\n"
        "print('listed', flush=True)\n"
        "main(['compare', 'maddpg', '--seeds', '1', '-f', sys.argv[1], '--ray', 'auto'])\n"
    )
    done = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert "recipes" in done.stdout and "listed" in done.stdout, done.stderr  # without --ray, as ever
    assert done.returncode == 2
    assert done.stderr.strip() == (
        'sb3-roundup: error: --ray needs Ray 2.x, which is not installed here: pip install "sb3-roundup[ray]"'
    )
    assert not (tmp_path / "maddpg").exists()


def wait_for(condition, process, timeout, what):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        if process.poll() is not None:
            raise AssertionError(f"the driver ended (status {process.returncode}) before {what}: {process.stdout.read()}")
        time.sleep(0.2)
    raise AssertionError(f"no {what} within {timeout} s")


def checkpoint_at(run):
    path = run / "checkpoints" / "latest.yml"
    try:
        return (yaml.safe_load(path.read_text()) or {}).get("timesteps")
    except (OSError, yaml.YAMLError):
        return None


def test_a_run_whose_node_dies_resumes_on_the_other_node_and_ctrl_c_leaves_it_resumable(cluster, tmp_path):
    """The last test of the module: it takes one of the cluster's two nodes away. The run is killed with
    its node between two checkpoints, retried on the other node from its checkpoint, stopped there by a
    Ctrl-C on the driver, and finished by the next compare, with the full step count and one unbroken
    curve, in one run folder."""
    command = [sys.executable, "-m", "sb3_roundup.cli", "compare", "maddpg", "--env", ENV, "--seeds", "1", "-f", str(tmp_path)]
    command += ["-n", "8640", "--eval-freq", "1440", "--save-freq", "2880", "--n-episodes", "4", "--ray", cluster.address]

    def ctrl_c_as_in_a_terminal():  # (even where the tests run in the background, which ignores SIGINT)
        signal.signal(signal.SIGINT, signal.SIG_DFL)

    def start():
        return subprocess.Popen(
            command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, preexec_fn=ctrl_c_as_in_a_terminal
        )

    driver = start()
    run, locks = tmp_path / "maddpg" / f"{ENV}_1", tmp_path / "ray" / "locks"
    try:
        wait_for(lambda: (checkpoint_at(run) or 0) >= 2880, driver, PATIENCE, "a first checkpoint")
        (lock,) = locks.glob("*.lock")
        (victim,) = [node for node in cluster.worker_nodes if node.node_id == yaml.safe_load(lock.read_text())["node_id"]]
        cluster.remove_node(victim, allow_graceful=False)  # the node dies, and the run with it, between checkpoints
        resumed_from = checkpoint_at(run)  # the checkpoint the retry starts from

        def retried_and_evaluated():  # the retry holds the key's lock on the other node and evaluated past its checkpoint
            holder, evaluations = yaml.safe_load(lock.read_text()) or {}, run / "evaluations.npz"
            if holder.get("node_id") in (None, victim.node_id) or evaluations.stat().st_mtime <= lock.stat().st_mtime:
                return False
            with np.load(evaluations) as npz:
                return len(npz["timesteps"]) > 0 and npz["timesteps"][-1] > resumed_from

        wait_for(retried_and_evaluated, driver, PATIENCE, "the retry's first evaluation")
        driver.send_signal(signal.SIGINT)  # Ctrl-C on the driver
        output, _ = driver.communicate(timeout=PATIENCE)
        assert driver.returncode == 130, output
        assert "interrupted: cancelling" in output
        latest = yaml.safe_load((run / "checkpoints" / "latest.yml").read_text())
        stopped = latest["timesteps"]
        assert resumed_from < stopped < 8640 and latest["model"] == f"rl_model_{stopped}_steps_interrupted.zip"  # resumable
        assert not list((tmp_path / "ray").glob("cancel-*"))  # (the driver's cancel file goes with it)
        driver = start()  # the next compare of the same folder finishes it
        output, _ = driver.communicate(timeout=PATIENCE)
    finally:
        if driver.poll() is None:
            driver.kill()
            driver.communicate()
    assert driver.returncode == 0, output
    assert yaml.safe_load(lock.read_text())["node_id"] != victim.node_id  # the retry ran on the other node

    first, retried, last = yaml.safe_load((run / ENV / "sessions.yml").read_text())
    assert first["steps_from"] == 0 and first["steps_to"] == retried["steps_from"] == resumed_from  # from its checkpoint
    assert (retried["steps_to"], last["steps_from"], last["steps_to"]) == (stopped, stopped, 8640)  # the full count
    with np.load(run / "evaluations.npz") as evaluations:
        assert list(evaluations["timesteps"]) == list(range(1440, 8641, 1440))  # one curve: no seam, no repeat
        assert evaluations["successes"].shape == (6, 50)
    assert (run / f"{ENV}.zip").exists() and os.listdir(run / "scores")
    assert len(list((tmp_path / "maddpg").iterdir())) == 1  # one run folder for the key, all along
    stopped_summary, finished_summary = sorted((tmp_path / "ray").glob("compare_*.md"))
    (row,) = [r for name, r in summary_rows(stopped_summary).items() if name.startswith("train ")]
    assert (row["state"], row["attempts"]) == ("cancelled", "2")  # retried once, then cancelled by the Ctrl-C
    (row,) = [r for name, r in summary_rows(finished_summary).items() if name.startswith("train ")]
    assert (row["state"], row["attempts"]) == ("finished", "1") and row["what"].endswith(f"(resumes {ENV}_1)")
    assert "| maddpg | maddpg, trained on the preset | 1 |" in output  # the table, as a local compare prints it

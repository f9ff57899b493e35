"""The rough edges a newcomer hit (issue 31): each bad input is one line and a non-zero exit with nothing
half-written, an interrupted or failing run says so in its exit status, a killed run's leftovers go at
its next resume, and the default output is one log table per interval (plus a progress bar on a terminal)."""

import errno
import os
import pickle
import pty
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import pytest
import torch as th
import yaml

from sb3_roundup import MADDPG
from sb3_roundup.cli import error_line, main

#: A tiny run: 20-step episodes, 2 arenas (6 agent slots), a small buffer, evaluations only at the end.
TINY = [
    "--env-kwargs",
    '{"max_steps": 20}',
    "-params",
    "n_envs:2",
    "learning_starts:100",
    "batch_size:16",
    "buffer_size:4000",
    "--eval-freq",
    "0",
    "--eval-episodes",
    "2",
]
#: What ``-i`` takes of TINY (a continued model keeps its networks and replay buffer size).
CONTINUED = ["--env-kwargs", '{"max_steps": 20}', "-params", "n_envs:2", "--eval-freq", "0", "--eval-episodes", "2"]


def cli(*args):
    return [sys.executable, "-m", "sb3_roundup.cli", *args]


def fails(argv, capsys, status=2):
    """Run the command line in process; return its one-line error after checking the exit status."""
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == status
    captured = capsys.readouterr()
    err = captured.err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert "error: error:" not in err.lower()
    return err


def snapshot(folder):
    """Every file under ``folder`` with its size and modification time."""
    return {str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns) for p in folder.rglob("*") if p.is_file()}


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    """A finished tiny maddpg run with a checkpoint and its replay buffer (copied by the tests that damage it)."""
    log = tmp_path_factory.mktemp("log")
    main(["train", "maddpg", "-n", "240", "-f", str(log), *TINY, "--save-freq", "0", "--verbose", "0"])
    return log / "maddpg" / "roundup-3v1_1"


def test_bad_values_are_one_line_before_anything_is_written_or_played(tmp_path, capsys):
    log = tmp_path / "log"
    train = ["train", "gcmsa", "-f", str(log), "-n", "200"]
    (tmp_path / "noext.onnx").write_bytes(b"an earlier export")
    for argv, message in [
        ([*train, "-params", "policy_kwargs:dict(bogus=1)"], "unknown policy_kwargs key(s) ['bogus'] for gcmsa"),
        ([*train, "-params", "policy_kwargs:{bogus: 1}"], "allowed: ['embed_dim', 'latent_dim'"),
        ([*train, "--device", "bogus"], "--device='bogus' is invalid: allowed cpu, cuda, cuda:N, mps or auto"),
        ([*train, "-params", "batch_size:-4", "learning_starts:0"], "batch_size=-4 is invalid: must be an integer >= 1"),
        ([*train, "-params", "learning_starts:-1"], "learning_starts=-1 is invalid: must be an integer >= 0"),
        ([*train, "-params", "train_freq:[1, stp]"], "train_freq=(1, 'stp') is invalid"),
        ([*train, "--env-kwargs", "{max_steps: 20}"], "--env-kwargs '{max_steps: 20}' is not valid JSON"),
        (["enjoy", "random", "--every", "0"], "argument --every: 0 is invalid: must be an integer >= 1"),
        (["enjoy", "random", "--every", "-3"], "argument --every: -3 is invalid: must be an integer >= 1"),
        (["enjoy", "random", "--gif", "/proc/x.gif"], "cannot write /proc/x.gif: /proc takes no new file"),
        (["enjoy", "random", "--png", "/proc/x.png"], "cannot write /proc/x.png"),
        (["export", "gcmsa", "--onnx", "/proc/x.onnx"], "cannot write /proc/x.onnx"),
        (
            ["export", "gcmsa", "--onnx", str(tmp_path / "noext")],
            f"{tmp_path / 'noext.onnx'} already exists; pass --overwrite",
        ),
        (["plot", str(tmp_path), "-o", "/proc/curves.png"], "cannot write /proc/curves_success.png"),
    ]:
        started = time.perf_counter()
        err = fails(argv, capsys)
        assert err.startswith("sb3-roundup") and message in err, err
        assert time.perf_counter() - started < 5, f"{argv} failed only after doing the work"
    assert not log.exists(), "a start that failed wrote into the log folder"
    assert (tmp_path / "noext.onnx").read_bytes() == b"an earlier export"
    assert error_line("Error: the file x could not be found\nsecond line") == (
        "sb3-roundup: error: the file x could not be found; second line\n"
    )


def test_a_start_that_fails_after_making_its_folder_removes_it_and_the_folders_it_made(tmp_path, capsys, finished_run):
    log = tmp_path / "log"
    not_a_model = tmp_path / "notes.zip"
    not_a_model.write_text("not a model")
    err = fails(["train", "maddpg", "-f", str(log), "-i", str(not_a_model), *CONTINUED], capsys)
    assert "notes.zip" in err
    assert not log.exists(), "a failed start left LOG/maddpg/"
    # -i with a file beside the model that is not a replay buffer: refused in one line, nothing unpickled.
    for name, content in [
        ("replay_buffer.npz", b"PK\x03\x04 cut short"),
        ("replay_buffer.pkl", pickle.dumps({"not": "a replay buffer"})),
    ]:
        given = tmp_path / name.split(".")[1]
        given.mkdir()
        shutil.copy(finished_run / "roundup-3v1.zip", given / "model.zip")
        (given / name).write_bytes(content)
        err = fails(["train", "maddpg", "-f", str(log), "-i", str(given / "model.zip"), *CONTINUED], capsys)
        assert name in err, err
        assert not log.exists()


def _damage_latest_without_timesteps(run):
    latest = yaml.safe_load((run / "checkpoints" / "latest.yml").read_text())
    del latest["timesteps"]
    (run / "checkpoints" / "latest.yml").write_text(yaml.safe_dump(latest))


def _damage_buffer(run):
    latest = yaml.safe_load((run / "checkpoints" / "latest.yml").read_text())
    path = run / "checkpoints" / latest["replay_buffer"]
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _damage_args(run, change):
    path = run / "roundup-3v1" / "args.yml"
    args = yaml.safe_load(path.read_text())
    change(args)
    path.write_text(yaml.safe_dump(args))


@pytest.mark.parametrize(
    "damage, message",
    [
        (_damage_latest_without_timesteps, "latest.yml: timesteps=None is invalid"),
        (lambda run: (run / "checkpoints" / "latest.yml").write_text("timesteps: [240\n"), "latest.yml is not valid YAML"),
        (_damage_buffer, "rl_model_replay_buffer_"),
        (lambda run: _damage_args(run, lambda a: a.pop("algo")), "args.yml lacks ['algo']"),
        (lambda run: _damage_args(run, lambda a: a.pop("n_timesteps")), "args.yml lacks ['n_timesteps']"),
        (lambda run: _damage_args(run, lambda a: a.update(bogus=1)), "args.yml has unknown key(s) ['bogus']; allowed:"),
        (lambda run: _damage_args(run, lambda a: a.update(device="bogus")), "--device='bogus' is invalid"),
        (lambda run: (run / "roundup-3v1" / "args.yml").write_text("algo: [maddpg\n"), "args.yml is not valid YAML"),
    ],
    ids=[
        "latest-no-timesteps",
        "latest-bad-yaml",
        "truncated-buffer",
        "args-no-algo",
        "args-no-steps",
        "args-unknown-key",
        "args-bad-device",
        "args-bad-yaml",
    ],
)
def test_a_resume_that_fails_is_one_line_and_writes_nothing(tmp_path, capsys, finished_run, damage, message):
    run = tmp_path / "run"
    shutil.copytree(finished_run, run)
    damage(run)
    before = snapshot(run)
    err = fails(["train", "--resume", str(run)], capsys)
    assert message in err, err
    assert snapshot(run) == before, "a failed resume wrote into the run folder (command.txt, a monitor file)"


def test_an_unwritable_run_folder_stops_in_one_line_keeps_the_last_checkpoint_and_resumes(tmp_path, capsys, monkeypatch):
    # As root, chmod does not stop writes; every file of a run is written atomically through a temporary
    # file made beside it (sb3_roundup.atomic), so creating that file fails as in a read-only folder.
    log = tmp_path / "log"
    run = log / "maddpg" / "roundup-3v1_1"
    real_mkstemp = tempfile.mkstemp

    def mkstemp(*args, dir=None, **kwargs):
        if dir is not None and str(dir).startswith(str(run)) and (run / "checkpoints" / "latest.yml").exists():
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), os.path.join(dir, ".x.tmp"))
        return real_mkstemp(*args, dir=dir, **kwargs)

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    argv = ["train", "maddpg", "-n", "1800", "-f", str(log), *TINY, "--save-freq", "600", "--verbose", "0"]
    err = fails(argv, capsys, status=1)
    latest = yaml.safe_load((run / "checkpoints" / "latest.yml").read_text())
    assert latest["timesteps"] < 1200
    assert re.search(
        r"training stopped at 1,2\d\d agent-steps: cannot write \S+rl_model_1\d+_steps\.zip: Permission denied", err
    )
    assert f"the run keeps its checkpoint at {latest['timesteps']:,} agent-steps" in err
    assert f"sb3-roundup train --resume {run}" in err
    assert (run / "checkpoints" / latest["model"]).is_file() and (run / "checkpoints" / latest["replay_buffer"]).is_file()
    assert not list(run.rglob(".*.tmp*")), "a failed write left a temporary file"
    monkeypatch.undo()  # the folder takes writes again
    main(["train", "--resume", str(run)])
    assert MADDPG.load(run / "roundup-3v1.zip").num_timesteps >= 1800


def test_sigterm_exits_143_and_the_resume_removes_a_killed_sessions_leftovers(tmp_path):
    log = tmp_path / "log"
    run = log / "maddpg" / "roundup-3v1_1"
    args = ["train", "maddpg", "-n", "100000", "-f", str(log), *TINY, "--save-freq", "600"]
    process = subprocess.Popen(cli(*args), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    latest_file = run / "checkpoints" / "latest.yml"
    deadline = time.monotonic() + 120
    while not latest_file.exists():
        assert process.poll() is None and time.monotonic() < deadline, "no checkpoint to interrupt after"
        time.sleep(0.2)
    process.send_signal(signal.SIGTERM)
    out, err = process.communicate(timeout=120)
    assert process.returncode == 128 + signal.SIGTERM == 143, err
    assert "interrupted at" in out and f"sb3-roundup train --resume {run}" in out
    latest = yaml.safe_load(latest_file.read_text())
    # What a kill -9 in the middle of writes leaves: hidden temporary files, an older checkpoint's buffer.
    buffer = run / "checkpoints" / latest["replay_buffer"]
    leftovers = [
        run / "checkpoints" / f".rl_model_{latest['timesteps'] + 600}_steps.zip.k2j4x.tmp.zip",
        run / ".evaluations.npz.a8b7c.tmp.npz",
        run / "roundup-3v1" / ".sessions.yml.q9w8e.tmp.yml",
        buffer.with_name(buffer.name.replace(f"_{latest['timesteps']}_steps", "_600_steps_old")),
    ]
    for path in leftovers:
        path.write_bytes(b"left by a kill")
    _damage_args(run, lambda a: a.update(n_timesteps=latest["timesteps"] + 240))  # (a short rest, for the test)
    done = subprocess.run(cli("train", "--resume", str(run)), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "removed 4 leftover file(s) of a stopped session" in done.stdout
    assert not any(path.exists() for path in leftovers)
    latest = yaml.safe_load(latest_file.read_text())
    assert [p.name for p in (run / "checkpoints").glob("rl_model_replay_buffer_*")] == [latest["replay_buffer"]]
    assert (run / "roundup-3v1.zip").is_file()


def test_the_log_table_prints_once_per_interval_and_cuda_without_cuda_is_said_once(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(th.cuda, "is_available", lambda: False)
    main(["train", "maddpg", "-n", "600", "-f", str(tmp_path), *TINY, "--save-freq", "0", "--device", "cuda"])
    out = capsys.readouterr().out
    steps = re.findall(r"\|\s+total_timesteps\s+\|\s+(\d+)", out)
    # 6 agent slots end their 20-step episodes together: one table per 120 agent-steps, each step count once.
    assert steps == ["120", "240", "360", "480", "600"], out
    assert out.count("CUDA is not available on this machine; training runs on the CPU") == 1
    assert "it/s" not in out  # no progress bar into a pipe or file


def test_a_progress_bar_with_the_time_left_on_a_terminal(tmp_path):
    master, slave = pty.openpty()
    args = ["train", "maddpg", "-n", "240", "-f", str(tmp_path), *TINY, "--save-freq", "0", "--verbose", "0"]
    process = subprocess.Popen(cli(*args), stdout=slave, stderr=subprocess.PIPE)
    os.close(slave)
    chunks = []
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:  # the terminal closed with the process
            break
        if not chunk:
            break
        chunks.append(chunk)
    os.close(master)
    assert process.wait(timeout=120) == 0, process.stderr.read()
    text = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", b"".join(chunks).decode(errors="replace"))
    assert re.search(r"\d+/240", text) and "it/s" in text and "<" in text, text  # done/total [elapsed < left, rate]


def test_evaluate_says_on_stdout_which_model_it_scored(capsys):
    main(["evaluate", "gcmsa", "-n", "1", "--env-kwargs", '{"max_steps": 5}'])
    out = capsys.readouterr().out
    assert re.search(r"^gcmsa: the shipped model \S+zoo/models/gcmsa/roundup-3v1/model\.zip$", out, re.MULTILINE), out

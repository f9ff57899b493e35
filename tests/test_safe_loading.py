"""Loading runs no code from the files it reads (issue 31): each payload is placed where an attacker would
put it, the real entry point reads it, and the test checks that the payload's marker file was never
written and that a clear one-line error (or, where the payload is in a field rebuilt from data, a
working model) came out.

Each payload is live: where plain SB3 / pickle loading of the same file is cheap, the test shows it does
write the marker, so that a test passing because the payload was inert is not possible.
"""

import base64
import json
import pickle
import zipfile
from pathlib import Path

import cloudpickle
import numpy as np
import pytest
import yaml

from sb3_roundup import GCMSA, make_vec_env
from sb3_roundup.algorithms.buffer_file import load_buffer
from sb3_roundup.cli import main
from sb3_roundup.zoo.hyperparams import build_experiment
from sb3_roundup.zoo.literals import parse_policy_kwargs
from sb3_roundup.zoo.paths import shipped_models
from sb3_roundup.zoo.safe_load import ModelFileError, load_model_file
from sb3_roundup.zoo.shipped import load_pretrained

QUICK = ["--env-kwargs", '{"max_steps": 20}', "--eval-episodes", "2", "--eval-freq", "0", "--save-freq", "240"]
QUICK_PARAMS = ["learning_starts:100", "n_envs:2", "batch_size:16", "buffer_size:2000"]
CONTINUED_PARAMS = QUICK_PARAMS[:3]  # (-i keeps the model's buffer size)


class Payload:
    """What an attacker pickles: unpickling it calls ``open(marker, "w")``, which creates the marker file."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def pickled(marker: Path) -> str:
    return base64.b64encode(cloudpickle.dumps(Payload(marker))).decode()


def poisoned_copy(source: Path, target: Path, marker: Path, field: str) -> Path:
    """``source`` with ``field`` of its ``data`` replaced by a pickled payload (SB3's own format for a
    pickled field), the weights unchanged."""
    with zipfile.ZipFile(source) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    data = json.loads(members["data"])
    data[field] = {":type:": "<class 'function'>", ":serialized:": pickled(marker)}
    members["data"] = json.dumps(data).encode()
    target.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(target, "w") as archive:
        for name, content in members.items():
            archive.writestr(name, content)
    return target


def one_line_exit(capsys, argv: list[str], code: int = 2) -> str:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == code
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "Traceback" not in err, err
    return err


@pytest.fixture(scope="module")
def model_file(tmp_path_factory) -> Path:
    """A GCMSA model of the shipped roundup-3v1 recipe (untrained: only its files matter here)."""
    experiment = build_experiment("gcmsa", "roundup-3v1", {"buffer_size": 2000, "n_envs": 1})
    kwargs = {k: v for k, v in experiment.algo_kwargs.items() if k != "action_noise"}
    model = GCMSA("MlpPolicy", make_vec_env("roundup-3v1", n_envs=1, seed=0), **kwargs)
    path = tmp_path_factory.mktemp("model") / "model.zip"
    model.save(path)
    return path


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory) -> Path:
    """A tiny finished run with a checkpoint and its replay buffer."""
    log = tmp_path_factory.mktemp("logs")
    main(["train", "gcmsa", "--env", "roundup-3v1", "-n", "480", "-f", str(log), *QUICK, "-params", *QUICK_PARAMS])
    return log / "gcmsa" / "roundup-3v1_1"


# ------------------------------------------------------------------ 1. a hyperparameter yml (and -params)
@pytest.mark.parametrize(
    "text, token",
    [
        ("dict(net_arch=[8], x=th.os.system('touch {marker}'))", "th.os.system"),
        ("dict(net_arch=[8], x=().__class__.__base__.__subclasses__())", "().__class__.__base__.__subclasses__"),
        ("dict(net_arch=[8], activation_fn=th.os)", "th.os"),
        ("dict(net_arch=[8], x=__import__('os').system('touch {marker}'))", "__import__('os').system"),
    ],
)
def test_a_policy_kwargs_payload_in_a_conf_folder_runs_nothing(tmp_path, capsys, text, token):
    marker = tmp_path / "MARKER"
    conf = tmp_path / "conf"
    conf.mkdir()
    (conf / "gcmsa.yml").write_text(yaml.safe_dump({"roundup-3v1": {"policy_kwargs": text.format(marker=marker)}}))
    argv = ["train", "gcmsa", "--env", "roundup-3v1", "-n", "100", "-f", str(tmp_path / "logs"), "--conf-folder", str(conf)]
    err = one_line_exit(capsys, argv)
    assert f"policy_kwargs: {token!r} is not allowed" in err or f'policy_kwargs: "{token}' in err
    assert not marker.exists()
    assert not (tmp_path / "logs" / "gcmsa").exists()  # nothing started


def test_a_policy_kwargs_payload_in_params_runs_nothing(tmp_path, capsys):
    marker = tmp_path / "MARKER"
    payload = f"policy_kwargs:dict(net_arch=[8], x=th.os.system('touch {marker}'))"
    err = one_line_exit(capsys, ["train", "gcmsa", "-n", "100", "-f", str(tmp_path), "-params", payload])
    assert "'th.os.system' is not allowed" in err and not marker.exists()


def test_policy_kwargs_strings_still_read_as_before():
    kwargs = parse_policy_kwargs("dict(net_arch=dict(pi=[64, 64], qf=[400, 300]), activation_fn=nn.Tanh, eps=-1e-3)")
    tanh = __import__("torch").nn.Tanh
    assert kwargs == {"net_arch": {"pi": [64, 64], "qf": [400, 300]}, "activation_fn": tanh, "eps": -1e-3}
    assert parse_policy_kwargs("{'n_critics': 1, 'optimizer_class': th.optim.AdamW}")["optimizer_class"].__name__ == "AdamW"


# ------------------------------------------------------------------ 2. a run folder's args.yml
def test_a_policy_kwargs_payload_in_args_yml_runs_nothing_on_resume(run_folder, tmp_path, capsys):
    marker = tmp_path / "MARKER"
    args_file = run_folder / "roundup-3v1" / "args.yml"
    original = args_file.read_text()
    args = yaml.safe_load(original)
    args["hyperparams"]["policy_kwargs"] = f"dict(net_arch=[8], x=th.os.system('touch {marker}'))"
    args_file.write_text(yaml.safe_dump(args))
    try:
        err = one_line_exit(capsys, ["train", "--resume", str(run_folder)])
    finally:
        args_file.write_text(original)
    assert "'th.os.system' is not allowed" in err and not marker.exists()


# ------------------------------------------------------------------ 3. a model zip
def test_the_model_payload_is_live_for_plain_sb3_load(model_file, tmp_path):
    """The control: SB3's own load (the trusting path) does run a pickled field."""
    marker = tmp_path / "MARKER"
    GCMSA.load(poisoned_copy(model_file, tmp_path / "evil.zip", marker, "lr_schedule"))
    assert marker.exists()


@pytest.mark.parametrize("algo, env_id", shipped_models())
def test_every_shipped_model_loads_without_unpickling_anything(algo, env_id, monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("a pickle was read")

    monkeypatch.setattr("stable_baselines3.common.save_util.cloudpickle.loads", refuse)
    monkeypatch.setattr("pickle.loads", refuse)
    model = load_pretrained(algo, env_id)
    assert model.observation_space.shape[0] > 0 and model.num_timesteps > 0


def _as_run(log: Path, model: Path) -> None:
    """Place ``model`` as the final model of a run ``log/gcmsa/roundup-3v1_1``, as a downloaded run folder has it."""
    run = log / "gcmsa" / "roundup-3v1_1"
    run.mkdir(parents=True)
    (run / "roundup-3v1.zip").write_bytes(model.read_bytes())


def test_a_pickled_schedule_in_a_model_is_rebuilt_and_runs_nothing(model_file, tmp_path, capsys, monkeypatch):
    """``lr_schedule`` is rebuilt from the plain learning rate: every entry point loads the model and
    plays or trains it, and the payload never runs."""
    marker = tmp_path / "MARKER"
    evil = poisoned_copy(model_file, tmp_path / "evil.zip", marker, "lr_schedule")
    log = tmp_path / "logs"
    _as_run(log, evil)
    main(["evaluate", "gcmsa", "--folder", str(log), "-n", "1", "--env-kwargs", '{"max_steps": 5}'])
    main(["enjoy", "gcmsa", "--folder", str(log), "--env-kwargs", '{"max_steps": 5}'])
    main(["export", "gcmsa", "--folder", str(log), "--onnx", str(tmp_path / "actor.onnx")])
    train = ["train", "gcmsa", "--env", "roundup-3v1", "-f", str(tmp_path / "runs"), *QUICK, "-params"]
    main([*train, *QUICK_PARAMS, "-n", "0", "--init-actor", str(evil)])
    main([*train, *CONTINUED_PARAMS, "-n", "100", "-i", str(evil)])
    zoo = tmp_path / "zoo"
    (zoo / "models" / "gcmsa" / "roundup-3v1").mkdir(parents=True)
    (zoo / "models" / "gcmsa" / "roundup-3v1" / "model.zip").write_bytes(evil.read_bytes())
    monkeypatch.setattr("sb3_roundup.zoo.paths.zoo_data", lambda: zoo)
    assert load_pretrained("gcmsa", "roundup-3v1").learning_rate == pytest.approx(GCMSA.load(model_file).learning_rate)
    capsys.readouterr()
    assert not marker.exists()


@pytest.mark.parametrize(
    "field, why",
    [
        ("policy_class", "its policy_class is not a plain reference to one of GCMSA's policies"),
        ("observation_space", "its observation space has no readable flat shape"),
        ("obs_layout", "it holds no readable observation layout"),
        ("train_freq", "its train_freq is not a plain (number, step or episode) pair"),
        ("something_else", "its field 'something_else' is a pickled <class 'function'> that the safe loader does not read"),
    ],
)
def test_a_pickled_field_the_loader_cannot_rebuild_is_refused_in_one_line(model_file, tmp_path, capsys, field, why):
    marker = tmp_path / "MARKER"
    evil = poisoned_copy(model_file, tmp_path / "evil.zip", marker, field)
    log = tmp_path / "logs"
    _as_run(log, evil)
    err = one_line_exit(capsys, ["evaluate", "gcmsa", "--folder", str(log), "-n", "1"])
    assert "cannot be loaded as data: " + why in err
    err = one_line_exit(capsys, ["train", "gcmsa", "-n", "100", "-f", str(tmp_path / "runs"), "--init-actor", str(evil)])
    assert why in err
    with pytest.raises(ModelFileError, match="cannot be loaded as data"):
        load_model_file(GCMSA, evil)
    assert not marker.exists()


def test_a_policy_class_of_another_algorithm_is_refused(model_file, tmp_path):
    with zipfile.ZipFile(model_file) as archive:
        data = json.loads(archive.read("data"))
    from stable_baselines3.td3.policies import TD3Policy

    data["policy_class"][":serialized:"] = base64.b64encode(cloudpickle.dumps(TD3Policy)).decode()
    evil = tmp_path / "other.zip"
    with zipfile.ZipFile(model_file) as source, zipfile.ZipFile(evil, "w") as target:
        for name in source.namelist():
            target.writestr(name, json.dumps(data) if name == "data" else source.read(name))
    with pytest.raises(ModelFileError, match=r"policy class stable_baselines3.td3.policies.TD3Policy is not one of GCMSA's"):
        load_model_file(GCMSA, evil)


# ------------------------------------------------------------------ 4. a replay buffer
def _pickled_buffer(path: Path, marker: Path) -> None:
    path.write_bytes(pickle.dumps(Payload(marker)))


def test_a_pickled_buffer_is_refused_on_resume_with_the_command_that_converts_it(run_folder, tmp_path, capsys):
    checkpoints = run_folder / "checkpoints"
    latest = yaml.safe_load((checkpoints / "latest.yml").read_text())
    assert latest["replay_buffer"].endswith(".npz")  # what this release writes
    marker = tmp_path / "MARKER"
    evil = checkpoints / "rl_model_replay_buffer_evil.pkl"
    _pickled_buffer(evil, marker)
    (checkpoints / "latest.yml").write_text(yaml.safe_dump({**latest, "replay_buffer": evil.name}))
    try:
        err = one_line_exit(capsys, ["train", "--resume", str(run_folder)])
        assert "is a pickle" in err and f"`sb3-roundup convert-buffer {evil}`" in err
        assert not marker.exists()
        # A pickle named .npz is not read either.
        disguised = checkpoints / "rl_model_replay_buffer_evil.npz"
        _pickled_buffer(disguised, marker)
        (checkpoints / "latest.yml").write_text(yaml.safe_dump({**latest, "replay_buffer": disguised.name}))
        err = one_line_exit(capsys, ["train", "--resume", str(run_folder)])
        assert "cannot be read" in err and not marker.exists()
    finally:
        (checkpoints / "latest.yml").write_text(yaml.safe_dump(latest))
        evil.unlink(missing_ok=True)
        (checkpoints / "rl_model_replay_buffer_evil.npz").unlink(missing_ok=True)


def test_a_pickled_buffer_beside_a_trained_agent_is_refused(run_folder, tmp_path, capsys):
    marker = tmp_path / "MARKER"
    model = tmp_path / "given" / "model.zip"
    model.parent.mkdir()
    model.write_bytes((run_folder / "roundup-3v1.zip").read_bytes())
    _pickled_buffer(model.with_name("replay_buffer.pkl"), marker)
    argv = ["train", "gcmsa", "-n", "100", "-f", str(tmp_path / "runs"), *QUICK, "-params", *CONTINUED_PARAMS]
    argv += ["-i", str(model)]
    err = one_line_exit(capsys, argv)
    assert "`sb3-roundup convert-buffer" in err and not marker.exists()
    assert not (tmp_path / "runs" / "gcmsa").exists()


def test_an_old_runs_pickled_buffer_converts_and_the_run_resumes(run_folder, tmp_path, capsys):
    """A run of an earlier release (its newest checkpoint's buffer a .pkl): resume refuses, convert-buffer
    writes the .npz and points latest.yml at it, and resume then continues with the same transitions."""
    old = tmp_path / "old"
    import shutil

    shutil.copytree(run_folder, old / "gcmsa" / "roundup-3v1_1")
    run = old / "gcmsa" / "roundup-3v1_1"
    checkpoints = run / "checkpoints"
    latest = yaml.safe_load((checkpoints / "latest.yml").read_text())
    model = GCMSA.load(checkpoints / latest["model"])
    load_buffer(model, checkpoints / latest["replay_buffer"])
    rows = model.replay_buffer.observations[: model.replay_buffer.pos].copy()
    pkl = checkpoints / latest["replay_buffer"].replace(".npz", ".pkl")
    model.save_replay_buffer(pkl)  # as an earlier release wrote it
    (checkpoints / latest["replay_buffer"]).unlink()
    (checkpoints / "latest.yml").write_text(yaml.safe_dump({**latest, "replay_buffer": pkl.name}))
    args = yaml.safe_load((run / "roundup-3v1" / "args.yml").read_text())
    args["n_timesteps"] += 240
    (run / "roundup-3v1" / "args.yml").write_text(yaml.safe_dump(args))

    err = one_line_exit(capsys, ["train", "--resume", str(run)])
    assert f"convert it with `sb3-roundup convert-buffer {pkl}`" in err
    main(["convert-buffer", str(pkl)])
    out = capsys.readouterr().out
    assert "latest.yml now names it" in out
    assert yaml.safe_load((checkpoints / "latest.yml").read_text())["replay_buffer"] == pkl.with_suffix(".npz").name
    with np.load(pkl.with_suffix(".npz"), allow_pickle=False) as data:
        assert np.array_equal(data["observations"], rows)
    err = one_line_exit(capsys, ["convert-buffer", str(pkl)])
    assert "already exists; pass --overwrite" in err
    main(["train", "--resume", str(run)])
    assert "resuming" in capsys.readouterr().out
    assert not pkl.exists()  # the resume removed the old buffer with the run's other leftovers
    assert yaml.safe_load((checkpoints / "latest.yml").read_text())["replay_buffer"].endswith(".npz")


def test_convert_buffer_refuses_what_is_not_a_buffer(tmp_path, capsys):
    path = tmp_path / "not_a_buffer.pkl"
    path.write_bytes(pickle.dumps({"a": 1}))
    err = one_line_exit(capsys, ["convert-buffer", str(path)])
    assert "holds a dict, not a replay buffer" in err and not path.with_suffix(".npz").exists()


# ------------------------------------------------------------------ 5. load_pretrained's env id
def test_load_pretrained_takes_only_known_presets_and_algorithms(model_file, tmp_path, monkeypatch):
    marker = tmp_path / "MARKER"
    zoo = tmp_path / "zoo"
    poisoned_copy(model_file, zoo / "x" / "model.zip", marker, "lr_schedule")  # what ../../x reaches
    (zoo / "models" / "gcmsa").mkdir(parents=True)
    monkeypatch.setattr("sb3_roundup.zoo.paths.zoo_data", lambda: zoo)
    assert (zoo / "models" / "gcmsa" / "../../x" / "model.zip").exists()
    with pytest.raises(ValueError, match=r"^unknown env '../../x'; allowed: \['roundup-3v1'"):
        load_pretrained("gcmsa", "../../x")
    with pytest.raises(ValueError, match=r"^unknown algorithm '../models'; allowed: \["):
        load_pretrained("../models", "roundup-3v1")
    assert not marker.exists()


def test_retired_policy_options_are_dropped_or_refused_as_by_plain_load(tmp_path):
    model = GCMSA("MlpPolicy", make_vec_env("roundup-3v1", n_envs=1, seed=0), buffer_size=1000, seed=0)
    model.policy_kwargs = {**model.policy_kwargs, "nearest_target_only": True}  # as an earlier release saved it
    model.save(tmp_path / "old")
    with pytest.raises(ValueError, match="nearest_target_only=True, which this release no longer has"):
        load_model_file(GCMSA, tmp_path / "old.zip")
    model.policy_kwargs = {**model.policy_kwargs, "nearest_target_only": False, "cognition_on_path": True}  # off: dropped
    model.save(tmp_path / "off")
    loaded = load_model_file(GCMSA, tmp_path / "off.zip")
    assert "nearest_target_only" not in loaded.policy_kwargs
    for key, value in model.actor.state_dict().items():
        assert np.array_equal(loaded.actor.state_dict()[key].numpy(), value.numpy())

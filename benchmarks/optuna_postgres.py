"""Distributed tuning against a real PostgreSQL server: several worker processes join one Optuna study.

Starts a throwaway PostgreSQL server (Debian's ``postgresql`` package) in a temporary data folder,
listening on 127.0.0.1 only, on a free port, with a random password; creates a database; runs
``--workers`` processes that each call ``sb3_roundup.zoo.tuning.optimize`` with the same
``postgresql://`` URL and study name (exactly what ``sb3-roundup train ALGO --optimize --storage URL
--study-name NAME`` runs on each machine); then prints how many trials each worker ran, the total,
the wall time and the best value. The server is stopped and its folder removed at the end, also
after an error or Ctrl-C.

Needs (as root on Debian): ``apt-get update && apt-get install -y postgresql`` and
``pip install psycopg2-binary``; ``--install`` runs both.

    python benchmarks/optuna_postgres.py                          # 2 workers x 4 trials of gcmsa
    python benchmarks/optuna_postgres.py --workers 3 --trials 4 --n-timesteps 6000
"""

from __future__ import annotations

import argparse
import contextlib
import glob
import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import textwrap
import time
from collections import Counter
from collections.abc import Iterator
from pathlib import Path

#: What every worker runs: the tuning entry point with the shared storage and study name.
WORKER = """
import json, sys
from sb3_roundup.zoo.tuning import optimize
kwargs = json.loads(sys.argv[1])
optimize(kwargs.pop("algo"), kwargs.pop("env_id"), **kwargs)
"""


def pg_bin(name: str) -> str:
    """A PostgreSQL server program (initdb, pg_ctl, createdb) of the newest installed version."""
    found = sorted(glob.glob(f"/usr/lib/postgresql/*/bin/{name}"), key=lambda p: int(Path(p).parts[4]))
    if found:
        return found[-1]
    on_path = shutil.which(name)
    if on_path:
        return on_path
    raise SystemExit(f"{name} not found: apt-get update && apt-get install -y postgresql (or run with --install)")


def install() -> None:
    """The server (Debian package) and the driver (into this Python), as root."""
    subprocess.run(["apt-get", "update", "-qq"], check=True)
    subprocess.run(
        ["apt-get", "install", "-y", "-qq", "postgresql"], check=True, env={**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    )
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "psycopg2-binary"], check=True)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def postgres_server(user: str, password: str, database: str) -> Iterator[str]:
    """A PostgreSQL server on 127.0.0.1 for the duration of the block; yields its URL.

    The data folder and the Unix socket live in a fresh temporary folder, removed afterwards. As root
    the server runs as the ``postgres`` system user (PostgreSQL refuses root).
    """
    root = Path(tempfile.mkdtemp(prefix="optuna-pg-"))
    data, sockets, pwfile, log = root / "data", root / "sockets", root / "pwfile", root / "server.log"
    sockets.mkdir()
    pwfile.write_text(password + "\n")
    as_postgres: list[str] = []
    if os.geteuid() == 0:
        shutil.chown(root, "postgres")
        shutil.chown(sockets, "postgres")
        shutil.chown(pwfile, "postgres")
        as_postgres = ["runuser", "-u", "postgres", "--"]
    port = free_port()
    pg_ctl = pg_bin("pg_ctl")
    started = False
    try:
        subprocess.run(
            [*as_postgres, pg_bin("initdb"), "-D", str(data), "-U", user, "--auth=scram-sha-256", f"--pwfile={pwfile}"],
            check=True,
            stdout=subprocess.DEVNULL,
        )
        options = f"-c listen_addresses=127.0.0.1 -p {port} -k {sockets}"
        subprocess.run([*as_postgres, pg_ctl, "-D", str(data), "-o", options, "-l", str(log), "-w", "start"], check=True)
        started = True
        env = {**os.environ, "PGPASSWORD": password}
        subprocess.run([pg_bin("createdb"), "-h", "127.0.0.1", "-p", str(port), "-U", user, database], check=True, env=env)
        yield f"postgresql://{user}:{password}@127.0.0.1:{port}/{database}"
    finally:
        if started:
            subprocess.run([*as_postgres, pg_ctl, "-D", str(data), "-m", "fast", "-w", "stop"], check=False)
            print("PostgreSQL server stopped")
        shutil.rmtree(root, ignore_errors=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--algo", default="gcmsa")
    parser.add_argument("--env", default="roundup-3v1")
    parser.add_argument("--workers", type=int, default=2, help="worker processes at once (default 2)")
    parser.add_argument("--trials", type=int, default=4, help="trials each worker runs (default 4)")
    parser.add_argument("--n-timesteps", type=int, default=4000, help="agent-steps per trial (default 4000)")
    parser.add_argument("--n-evaluations", type=int, default=2)
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--env-kwargs", default='{"max_steps": 50}', help="RoundupConfig overrides as JSON")
    parser.add_argument("--overrides", default='{"learning_starts": 500}', help="fixed hyperparameters as JSON")
    parser.add_argument("--sampler", default="tpe")
    parser.add_argument("--pruner", default="median")
    parser.add_argument("--n-startup-trials", type=int, default=2, help="random trials before TPE and the pruner act")
    parser.add_argument("--install", action="store_true", help="apt-get install postgresql and pip install psycopg2-binary")
    args = parser.parse_args()
    if args.install:
        install()
    try:
        import psycopg2  # noqa: F401
    except ImportError:
        raise SystemExit("the PostgreSQL driver is missing: pip install psycopg2-binary (or run with --install)") from None
    signal.signal(signal.SIGTERM, _interrupt)
    logs = Path(tempfile.mkdtemp(prefix="optuna-logs-"))
    try:
        run(args, logs)
    finally:
        shutil.rmtree(logs, ignore_errors=True)


def _interrupt(signum: int, frame: object) -> None:
    """A kill of the script (SIGTERM) unwinds like Ctrl-C: workers ended, server stopped, folders removed."""
    raise KeyboardInterrupt


def run(args: argparse.Namespace, logs: Path) -> None:
    """Start the server, run the workers at once, report; the server is stopped whatever happens."""
    import optuna

    from sb3_roundup.zoo.tuning import best_block, open_storage, shown_url

    study_name = f"{args.algo}_{args.env}_distributed"
    workers: list[subprocess.Popen[str]] = []
    version = subprocess.run([pg_bin("pg_ctl"), "--version"], capture_output=True, text=True).stdout.strip()
    with postgres_server("tuner", secrets.token_hex(12), "optuna") as url:
        print(f"{version}: server on {shown_url(url)}", flush=True)
        common = {
            "algo": args.algo,
            "env_id": args.env,
            "n_trials": args.trials,
            "n_timesteps": args.n_timesteps,
            "n_evaluations": args.n_evaluations,
            "eval_episodes": args.eval_episodes,
            "env_kwargs": json.loads(args.env_kwargs),
            "overrides": json.loads(args.overrides),
            "sampler": args.sampler,
            "pruner": args.pruner,
            "n_startup_trials": args.n_startup_trials,
            "storage": url,
            "study_name": study_name,
            "verbose": 1,
        }
        try:
            start = time.perf_counter()
            for k in range(args.workers):
                kwargs = {**common, "log_folder": str(logs / f"worker{k}")}
                workers.append(
                    subprocess.Popen(
                        [sys.executable, "-c", textwrap.dedent(WORKER), json.dumps(kwargs)],
                        stdout=subprocess.PIPE,
                        stderr=subprocess.STDOUT,
                        text=True,
                    )
                )
            outputs = [w.communicate()[0] for w in workers]
            wall = time.perf_counter() - start
        finally:
            for w in workers:
                if w.poll() is None:
                    w.kill()
                    w.wait()
        for k, (w, out) in enumerate(zip(workers, outputs, strict=True)):
            trial_lines = [line for line in out.splitlines() if line.startswith("trial ")]
            print(f"\n--- worker {k} (pid {w.pid}, exit {w.returncode}): {len(trial_lines)} trial line(s)")
            print("\n".join(trial_lines) if w.returncode == 0 else out[-3000:])
        study = optuna.load_study(study_name=study_name, storage=open_storage(url, logs / "unused.db"))
        per_worker = Counter(t.user_attrs.get("worker", "?") for t in study.trials)
        states = Counter(t.state.name for t in study.trials)
        numbers = sorted(t.number for t in study.trials)
        print("\n=== distributed study", study_name)
        for w in workers:
            mine = [key for key in per_worker if key.endswith(f":{w.pid}")]
            print(f"worker pid {w.pid}: {sum(per_worker[key] for key in mine)} trials")
        print(f"total: {len(study.trials)} trials ({dict(states)}), numbers {numbers}, expected {args.workers * args.trials}")
        print(f"wall time: {wall:.1f} s for {args.workers} workers x {args.trials} trials of {args.n_timesteps:,} agent-steps")
        total = len(study.trials)
        complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
        if complete:
            best = study.best_trial
            print(
                f"best value: {best.value:.4f} (trial {best.number}, success {best.user_attrs['success_rate']:.2f}, "
                f"team reward {best.user_attrs['team_reward']:.1f}, worker {best.user_attrs['worker']})"
            )
            print(best_block(study, args.algo, args.env, args.n_timesteps))
        else:
            print("best value: none (no trial completed)")
    failed = [w for w in workers if w.returncode != 0]
    if failed or total != args.workers * args.trials:
        raise SystemExit(1)


if __name__ == "__main__":
    main()

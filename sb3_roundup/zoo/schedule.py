"""The compare scheduler: a recipe's seed as run folders, found by key or trained, stage by stage.

Each stage's run key (``sb3_roundup.zoo.runs``) follows from the recipe alone: its configuration,
and for a stage after the first the previous stage's key and which of its models it starts from.
So the last stage is looked up first, and an earlier stage is looked at only when a later one has
to be trained from it: a recipe whose runs are kept without their models (``results/``) is scored
again from the last stage's score records, and nothing is trained twice. A run of the right key
that has not finished is never duplicated: the error says how to resume it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sb3_roundup.env.config import observation_overrides
from sb3_roundup.zoo.averaging import average_actor, averaged_model_path, checkpoints_from
from sb3_roundup.zoo.callbacks import read_latest
from sb3_roundup.zoo.hyperparams import build_experiment
from sb3_roundup.zoo.recipes import Recipe
from sb3_roundup.zoo.runs import LAST_CHECKPOINT, RunIndex, is_finished, resolved_config, run_key, trained_steps
from sb3_roundup.zoo.scores import Scored
from sb3_roundup.zoo.train import TrainArgs, train

#: Checkpoints a stage 1 keeps when its actor may be averaged (every 1/16 of its budget).
AVERAGING_CHECKPOINTS = 16


@dataclass(frozen=True)
class StagePlan:
    """One stage of a recipe's seed: its run's settings and key, and what it starts from."""

    index: int
    env: str
    steps: int
    hyperparams: dict[str, Any]
    env_kwargs: dict[str, Any]
    start: str | None  # None, "init_actor" or "trained_agent"
    source_model: str | None  # the previous stage's model, as a path inside its run folder
    key: str


def plan(recipe: Recipe, preset: str, seed: int, n_timesteps: int | None) -> list[StagePlan]:
    """The stages of ``recipe`` for ``seed`` on ``preset``, each with its run key."""
    budgets = recipe.budgets(preset, n_timesteps)
    stages: list[StagePlan] = []
    for index, stage in enumerate(recipe.stages):
        env, hyperparams = recipe.stage_env(index, preset), recipe.stage_hyperparams(index)
        experiment = build_experiment(recipe.algo, env, hyperparams, stage.env_kwargs)
        start = source = None
        if index > 0:
            previous = stages[-1]
            start = "init_actor" if stage.start == "actor" else "trained_agent"
            source = LAST_CHECKPOINT if stage.start == "model" else final_model_name(recipe, previous, budgets)
        reference = None if start is None else {start: {"run": stages[-1].key, "model": source}}
        key = run_key(resolved_config(recipe.algo, env, seed, budgets[index], experiment.hyperparams, reference))
        stages.append(StagePlan(index, env, budgets[index], hyperparams, dict(stage.env_kwargs), start, source, key))
    return stages


def final_model_name(recipe: Recipe, stage: StagePlan, budgets: tuple[int, ...]) -> str:
    """The model a stage hands on (to the next stage, or to be scored): its final model, or for stage 1
    with ``average_from`` its averaged actor."""
    average = recipe.average_steps(budgets) if stage.index == 0 else None
    return f"{stage.env}.zip" if average is None else averaged_model_path(Path("."), stage.env, average).name


class Scheduler:
    """Finds or trains the runs of recipes' seeds in one log folder (one :class:`RunIndex`)."""

    def __init__(
        self,
        log_folder: Path,
        eval_freq: int | None = None,
        verbose: int = 1,
        allow_training: bool = True,
        save_freq: int | None = None,
    ) -> None:
        self.log_folder, self.eval_freq, self.verbose = Path(log_folder), eval_freq, verbose
        self.allow_training, self.save_freq = allow_training, save_freq
        self.index = RunIndex(log_folder)

    def scored(
        self, recipe: Recipe, preset: str, seed: int, n_timesteps: int | None, has_score: Callable[[Scored], bool]
    ) -> Scored:
        """What ``recipe``'s ``seed`` is scored as, training the stages that are missing.

        :param has_score: whether a run already holds the score wanted (then its model may be gone).
        """
        stages = plan(recipe, preset, seed, n_timesteps)
        budgets = tuple(stage.steps for stage in stages)
        last = stages[-1]
        model_name = final_model_name(recipe, last, budgets)
        scorable = self._scorable(recipe, preset, last, model_name, has_score)
        run = self._find(recipe, last, scorable, what=f"{model_name} or a score of it")
        if run is None:
            run = self._train(recipe, stages, seed, len(stages) - 1)
        scored = self._scored(recipe, preset, run, model_name, last.key)
        if model_name != f"{last.env}.zip" and not scored.model.exists() and not has_score(scored):
            average_actor(run, recipe.algo, last.env, recipe.average_steps(budgets))
        return scored

    def missing(
        self, recipe: Recipe, preset: str, seed: int, n_timesteps: int | None, has_score: Callable[[Scored], bool]
    ) -> list[tuple[StagePlan, Path | None]]:
        """The stages :meth:`scored` would train for ``recipe``'s ``seed``, first to last, found as it finds
        them but trained by someone else (the stages of a seed on a cluster, ``sb3_roundup.zoo.ray_executor``).

        Each comes with the unfinished run of its key to resume, or ``None`` for a new run. A stage with
        an unfinished run is the first one listed: that run started from the stages before it already.

        :raises ValueError: as :meth:`scored`, when a key's finished runs all lack what is needed.
        """
        stages = plan(recipe, preset, seed, n_timesteps)
        last = stages[-1]
        model_name = final_model_name(recipe, last, tuple(stage.steps for stage in stages))
        usable, what = self._scorable(recipe, preset, last, model_name, has_score), f"{model_name} or a score of it"
        todo: list[tuple[StagePlan, Path | None]] = []
        for stage in reversed(stages):
            found, unfinished = self._lookup(recipe, stage, usable, what)
            if found is not None:
                break
            todo.insert(0, (stage, unfinished))
            if unfinished is not None or stage.index == 0:
                break
            usable, what = self._holder(recipe, stages[stage.index - 1], stage.source_model), stage.source_model
        return todo

    def _scorable(
        self, recipe: Recipe, preset: str, last: StagePlan, model_name: str, has_score: Callable[[Scored], bool]
    ) -> Callable[[Path], bool]:
        """Whether a finished run of the last stage can be scored: it holds the score or the model to play."""

        def scorable(run: Path) -> bool:
            scored = self._scored(recipe, preset, run, model_name, last.key)
            return has_score(scored) or self._holds(run, recipe, last, model_name)

        return scorable

    def _holder(self, recipe: Recipe, stage: StagePlan, model_name: str) -> Callable[[Path], bool]:
        """Whether a finished run of ``stage`` holds ``model_name``, the model the next stage starts from."""
        return lambda run: self._holds(run, recipe, stage, model_name)

    def _scored(self, recipe: Recipe, preset: str, run: Path, model_name: str, key: str) -> Scored:
        observation = observation_overrides(recipe.stages[-1].env_kwargs)  # (its reward and arena: the preset's)
        return Scored(run, recipe.algo, run / model_name, preset, recipe.view, key, observation)

    def _holds(self, run: Path, recipe: Recipe, stage: StagePlan, model_name: str) -> bool:
        """Whether a finished run holds the model ``model_name`` a later stage or a score needs (an
        averaged actor: or the final model and two checkpoints or more to average)."""
        if model_name == LAST_CHECKPOINT:
            latest = read_latest(run / "checkpoints")
            return latest is not None and (run / "checkpoints" / latest["model"]).exists()
        if (run / model_name).exists():
            return True
        if model_name == f"{stage.env}.zip":
            return False
        from_steps = int(model_name.rsplit("_", 1)[1].removesuffix(".zip"))
        return (run / f"{stage.env}.zip").exists() and len(checkpoints_from(run, from_steps)) >= 2

    def _find(self, recipe: Recipe, stage: StagePlan, usable: Callable[[Path], bool], what: str) -> Path | None:
        """The first finished run of the stage's key that ``usable`` accepts; ``None`` if the key has no run.

        :raises ValueError: if the key's runs all stopped early (resume one), or all finished without ``what``.
        """
        found, run = self._lookup(recipe, stage, usable, what)
        if found is not None:
            if self.verbose:
                print(f"reusing {found} ({stage.steps:,} agent-steps on {stage.env}, run key {stage.key})")
            return found
        if run is not None:
            steps = trained_steps(run, stage.env)
            where = f" at {steps[0]:,} of {steps[1]:,} agent-steps" if steps else ""
            raise ValueError(
                f"{run} is this configuration's run (key {stage.key}) and has not finished{where}: "
                f"if it is not training now, resume it with `sb3-roundup train --resume {run}`"
            )
        return None

    def _lookup(
        self, recipe: Recipe, stage: StagePlan, usable: Callable[[Path], bool], what: str
    ) -> tuple[Path | None, Path | None]:
        """``(the first finished run of the stage's key that usable accepts, else None; the first unfinished
        run of the key, else None)``.

        :raises ValueError: if the key's runs all finished without ``what``.
        """
        runs = self.index.runs(recipe.algo, stage.env, stage.key)
        finished = [run for run in runs if is_finished(run, stage.env)]
        for run in finished:
            if usable(run):
                return run, None
        unfinished = [run for run in runs if run not in finished]
        if unfinished:
            return None, unfinished[0]
        if finished:
            raise ValueError(
                f"{', '.join(map(str, finished))} finished this configuration (key {stage.key}) but kept neither {what}: "
                "restore its files (models are not kept in results/), or move it away to train it again"
            )
        return None, None

    def _train(self, recipe: Recipe, stages: list[StagePlan], seed: int, index: int) -> Path:
        """Train stage ``index`` (and before it whichever earlier stage it needs); return its run."""
        run = train(self.stage_args(recipe, stages, seed, index))
        stage = stages[index]
        self.index.add(run, recipe.algo, stage.env, stage.key)
        return run

    def stage_args(self, recipe: Recipe, stages: list[StagePlan], seed: int, index: int) -> TrainArgs:
        """The arguments that train stage ``index`` of ``recipe``'s ``seed`` (training first whichever
        earlier stage it starts from and has no run: none, once a cluster's tasks made them in order).

        :raises ValueError: where training is not allowed (the test split).
        """
        stage = stages[index]
        if not self.allow_training:
            raise ValueError(
                f"no finished run of {recipe.name!r} stage {index + 1} ({recipe.algo} on {stage.env}, seed {seed}, "
                f"{stage.steps:,} agent-steps, key {stage.key}): the test split scores finished recipes only; "
                "train it with `sb3-roundup compare` on the validation split first"
            )
        args: dict[str, Any] = {}
        if index > 0:
            previous = stages[index - 1]
            source = self._find(
                recipe, previous, lambda run: self._holds(run, recipe, previous, stage.source_model), stage.source_model
            )
            if source is None:
                source = self._train(recipe, stages, seed, index - 1)
            args[stage.start] = str(self._source_model(recipe, stages, source, stage))
        budgets = tuple(s.steps for s in stages)
        averaged = index == 0 and (recipe.average_steps(budgets) is not None or recipe.view is not None)
        if averaged:  # (the averaged actor reads these checkpoints: they keep their own spacing)
            args["save_freq"] = max(1, stage.steps // AVERAGING_CHECKPOINTS)
        elif self.save_freq is not None:
            args["save_freq"] = self.save_freq
        frequency = self.eval_freq if self.eval_freq is not None else max(1, stage.steps // 10)
        return TrainArgs(
            recipe.algo,
            stage.env,
            stage.steps,
            seed,
            str(self.log_folder),
            hyperparams=dict(stage.hyperparams),
            env_kwargs=dict(stage.env_kwargs),
            eval_freq=frequency,
            verbose=self.verbose,
            **args,
        )

    def _source_model(self, recipe: Recipe, stages: list[StagePlan], source: Path, stage: StagePlan) -> Path:
        """The file of ``source`` (the previous stage's run) that ``stage`` starts from."""
        previous = stages[stage.index - 1]
        if stage.source_model == LAST_CHECKPOINT:
            latest = read_latest(source / "checkpoints")
            return source / "checkpoints" / latest["model"]
        if stage.source_model != f"{previous.env}.zip":
            return average_actor(source, recipe.algo, previous.env, recipe.average_steps(tuple(s.steps for s in stages)))
        return source / stage.source_model

"""Curricula across presets, as ``compare`` trains them: stage 1 on an easier preset, stage 2 on the
preset itself with its actor started from stage 1's (``sb3-roundup train --init-actor``) and its
critic fresh (``critic_warmup``). With a *rehearsal*, stage 2 plays the preset with some of its
settings eased (``--env-kwargs``, e.g. the 2.5 km arena of the one-target presets), and a stage 3
continues stage 2's whole model, critic and replay buffer included (``--trained-agent``), on the
preset itself. The stages together keep the preset's budget in episodes (the paper's 2000
episodes of 200 steps), so that a curriculum run is compared with a plain one on the same number
of episodes; the evaluation is always on the preset itself.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from sb3_roundup.env.config import make_config
from sb3_roundup.zoo.hyperparams import build_experiment


@dataclass(frozen=True)
class Curriculum:
    """:param algo: the algorithm of both stages.
    :param first_env: stage 1's preset.
    :param first_share: the share of the preset's episodes that stage 1 plays; at 1, stage 2 trains
        nothing (a zero-shot transfer: stage 1's actor in a model of the preset, evaluated there).
    :param critic_warmup: stage 2's gradient steps that train only the fresh critic under the
        transferred actor.
    :param actor_anchor: stage 2's weight of the distance from the transferred actor's actions in
        the actor loss (the ``actor_anchor`` hyperparameter; 0 leaves it out).
    :param actor_anchor_steps: the gradient steps over which that weight falls to 0 (0: constant).
    :param rehearsal: ``RoundupConfig`` overrides of stage 2 (``None``: no rehearsal, stage 2 plays
        the preset itself and is the last stage).
    :param rehearsal_share: the share of the preset's episodes that stage 2 plays, with a rehearsal.
    :param hyperparams: stage 2's other ``-params`` overrides (stage 3, which continues stage 2's
        model, keeps them).
    :param shared_hyperparams: ``-params`` overrides of every stage, stage 1 included (e.g. the
        consistency weights of an ablation); stage 2's own are laid over them.
    :param first_env_kwargs: ``RoundupConfig`` overrides of stage 1 (``--env-kwargs``; e.g. the
        preset's larger arena), by default none.
    :param average_from: stage 2 starts from stage 1's actor averaged over its checkpoints from this
        share of stage 1's agent-steps on (``sb3_roundup.zoo.averaging``; 0, the default: stage 1's
        final actor)."""

    algo: str
    first_env: str
    first_share: float
    critic_warmup: int
    actor_anchor: float = 0.0
    actor_anchor_steps: int = 0
    rehearsal: dict[str, Any] | None = None
    rehearsal_share: float = 0.0
    hyperparams: dict[str, Any] | None = None
    shared_hyperparams: dict[str, Any] | None = None
    first_env_kwargs: dict[str, Any] | None = None
    average_from: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.average_from < 1.0:
            raise ValueError(f"average_from={self.average_from!r} is invalid: must be in [0, 1)")

    def stage_one_hyperparams(self) -> dict[str, Any]:
        """The ``-params`` overrides of stage 1."""
        return dict(self.shared_hyperparams or {})

    def stage_two_hyperparams(self) -> dict[str, Any]:
        """The ``-params`` overrides of stage 2."""
        anchor: dict[str, Any] = {"actor_anchor": self.actor_anchor} if self.actor_anchor > 0 else {}
        if self.actor_anchor > 0 and self.actor_anchor_steps > 0:
            anchor["actor_anchor_steps"] = self.actor_anchor_steps
        shared = self.stage_one_hyperparams()
        return {**shared, "critic_warmup": self.critic_warmup, **anchor, **(self.hyperparams or {})}


#: GCMSA's default networks with ``nearest_target_only``, as a ``-params policy_kwargs:`` value.
NEAREST_TARGET_POLICY = "dict(embed_dim=64, net_arch=[128], n_heads=4, latent_dim=8, nearest_target_only=True)"
#: The same, reading a 4 km arena's lengths in a 2.5 km arena's units (``length_scale``).
SCALED_NEAREST_TARGET_POLICY = (
    "dict(embed_dim=64, net_arch=[128], n_heads=4, latent_dim=8, nearest_target_only=True, length_scale=1.6)"
)
#: The same, attending to its three nearest teammates only: a roundup-4v1 actor sees a two-target
#: preset as a roundup-4v1 (one target, three teammates, a 2.5 km arena's units).
AS_4V1_POLICY = SCALED_NEAREST_TARGET_POLICY[:-1] + ", nearest_teammates=3)"
#: The same, with at most four UAVs (roundup-4v1's team) after a known target while another is still
#: to be found; the others search.
AS_4V1_SEARCH_POLICY = AS_4V1_POLICY[:-1] + ", pursuit_capacity=4)"
#: AS_4V1_SEARCH_POLICY for an actor trained in the 4 km arena itself: its lengths as they are.
OPEN_SEARCH_POLICY = NEAREST_TARGET_POLICY[:-1] + ", nearest_teammates=3, pursuit_capacity=4)"

# 500 episodes on roundup-4v1 (no change there: one target), then 1500 on the preset with the actor
# attending to its nearest known target only, anchored (0.3) to stage 1's actions: the shipped 4v1
# actor with the option doubled its zero-shot success on roundup-6v2 (0.32 against 0.16) and
# fine-tuned so reached 0.40 / 0.38 (docs/results.md, "Two targets at once").
_NEAREST_TARGET = Curriculum(
    "gcmsa", "roundup-4v1", 0.25, 6000, actor_anchor=0.3, hyperparams={"policy_kwargs": NEAREST_TARGET_POLICY}
)

# gcmsa-zero-shot-search (below) with stage 1's actor averaged over its checkpoints from half its budget on.
_ZERO_SHOT_AVERAGED = Curriculum(
    "gcmsa", "roundup-4v1", 1.0, 0, hyperparams={"policy_kwargs": AS_4V1_SEARCH_POLICY}, average_from=0.5
)

CURRICULA: dict[str, Curriculum] = {
    # A quarter of the episodes on roundup-4v1 (500 of 2000: 400,000 agent-steps, where GCMSA's
    # recipe solves 4v1), then the rest on the preset, where GCMSA from scratch learns nothing on
    # roundup-6v2. Without the anchor the fine-tuned actor collapses once it trains; with it (5.0)
    # it holds what it brought (docs/results.md, "roundup-6v2").
    "gcmsa-curriculum": Curriculum("gcmsa", "roundup-4v1", 0.25, 6000, actor_anchor=5.0),
    # 500 episodes on roundup-4v1, 500 on the preset in roundup-4v1's 2.5 km arena with the actor
    # anchored (0.3, constant; a fading anchor let the actor collapse as it faded), then 1000 on
    # the preset, continuing that whole model, critic and anchor included: the one recipe so far
    # whose last stage improves on roundup-6v2 (docs/results.md, "roundup-6v2").
    "gcmsa-rehearsal": Curriculum(
        "gcmsa", "roundup-4v1", 0.25, 3000, actor_anchor=0.3, rehearsal={"arena_size": 2500.0}, rehearsal_share=0.25
    ),
    "gcmsa-nearest-target": _NEAREST_TARGET,
    # gcmsa-nearest-target with stage 2's actor reading the 4 km presets' lengths in a 2.5 km arena's units
    # (length_scale 1.6): stage 1's actor then sees the capture ring and its pursuit at the sizes it
    # learnt them; unchanged, the shipped 4v1 actor so scored 0.55 on roundup-6v2 against 0.39
    # (docs/results.md, "The arena's scale"). Not yet trained.
    "gcmsa-nearest-target-scaled": replace(_NEAREST_TARGET, hyperparams={"policy_kwargs": SCALED_NEAREST_TARGET_POLICY}),
    # All 2000 episodes on roundup-4v1 (1.6M agent-steps: GCMSA's 4v1 recipe), none on the preset:
    # stage 1's actor as it is, attending to its nearest target and reading the 4 km arena in a 2.5 km
    # arena's units: over three seeds it so rounds up both targets in 0.54 / 0.63 of roundup-6v2's /
    # 8v2's held-out episodes (docs/results.md, "The zero-shot transfer as a recipe").
    "gcmsa-zero-shot-scaled": Curriculum(
        "gcmsa", "roundup-4v1", 1.0, 0, hyperparams={"policy_kwargs": SCALED_NEAREST_TARGET_POLICY}
    ),
    # gcmsa-zero-shot-scaled with the actor attending to its three nearest teammates, as many as it
    # learnt with on roundup-4v1, not to all five / seven: its soft attention then reads no diluted
    # context (docs/results.md, "As many teammates as it learnt with").
    "gcmsa-zero-shot-as-4v1": Curriculum("gcmsa", "roundup-4v1", 1.0, 0, hyperparams={"policy_kwargs": AS_4V1_POLICY}),
    # gcmsa-zero-shot-as-4v1 with four UAVs at most, roundup-4v1's team, after a known target while the
    # other is still to be found: the rest search instead of flying in a pack of six or eight, and
    # the second target is found sooner (docs/results.md, "Four after a target, the rest searching").
    "gcmsa-zero-shot-search": Curriculum("gcmsa", "roundup-4v1", 1.0, 0, hyperparams={"policy_kwargs": AS_4V1_SEARCH_POLICY}),
    # gcmsa-zero-shot-search with stage 1's actor averaged over the checkpoints of its second half (800k
    # to 1.6M agent-steps, every 100k): on roundup-6v2's validation episodes each of those checkpoints
    # scores 0.35-0.71 and their mean actor 0.67-0.74 over three seeds, as well as the best of them or
    # better (docs/results.md, "One actor for the second half of stage 1").
    "gcmsa-zero-shot-averaged": _ZERO_SHOT_AVERAGED,
    # gcmsa-zero-shot-averaged over stage 1's last quarter only (1.2M to 1.6M agent-steps): on 2,000 of
    # roundup-6v2's validation episodes, the actors of seeds 0 / 1 / 4 / 5 so averaged score 0.76 / 0.78 /
    # 0.74 / 0.70 against 0.73 / 0.73 / 0.69 / 0.70 from the half (docs/results.md, "One actor for the
    # second half of stage 1").
    "gcmsa-zero-shot-averaged-late": replace(_ZERO_SHOT_AVERAGED, average_from=0.75),
    # gcmsa-zero-shot-search with stage 1 in the two-target presets' 4 km arena: the 2.5 km actors round up
    # roundup-4v1's one target in that arena in 0.65-0.70 of the episodes, where the scripted
    # controller does 0.89. Worse: trained in the 4 km arena the actor rounds up less there and finds the
    # second target less often, 0.35 / 0.56 held out on roundup-6v2 / 8v2 over two seeds against 0.57 / 0.73
    # (docs/results.md, "Four after a target, the rest searching").
    "gcmsa-zero-shot-open-search": Curriculum(
        "gcmsa",
        "roundup-4v1",
        1.0,
        0,
        hyperparams={"policy_kwargs": OPEN_SEARCH_POLICY},
        first_env_kwargs={"arena_size": 4000.0},
    ),
    # gcmsa-zero-shot-as-4v1 with stage 1 on roundup-4v1's team and arena with two targets, its actor
    # attending to its nearest target from the start, so that it learns to go on to the second target
    # after a catch. Stage 1 hardly learns: 0.00 / 0.04 success at 480k agent-steps over two seeds
    # (docs/results.md, "A stage 1 with two targets"); stopped there.
    "gcmsa-zero-shot-two-targets": Curriculum(
        "gcmsa",
        "roundup-4v1",
        1.0,
        0,
        hyperparams={"policy_kwargs": AS_4V1_POLICY},
        shared_hyperparams={"policy_kwargs": NEAREST_TARGET_POLICY},
        first_env_kwargs={"n_targets": 2},
    ),
    # gcmsa-nearest-target with stage 1 in the two-target presets' 4 km arena, where the one-target actors of
    # the 2.5 km arena find and round up their target far less often than the scripted controller
    # (docs/results.md, "What is left is the 4 km arena"). Under test.
    "gcmsa-nearest-target-open": replace(_NEAREST_TARGET, first_env_kwargs={"arena_size": 4000.0}),
    # gcmsa-rehearsal with the consistency terms off in every stage (alpha = lambda = beta = 0): roundup-3v1
    # actors trained without them carried over to roundup-6v2's 4 km arena twice as well as GCMSA's
    # (docs/results.md, "Is the goal consistency in the way on two targets?").
    "gcmsa-rehearsal-no-consistency": Curriculum(
        "gcmsa",
        "roundup-4v1",
        0.25,
        3000,
        actor_anchor=0.3,
        rehearsal={"arena_size": 2500.0},
        rehearsal_share=0.25,
        shared_hyperparams={"alpha": 0.0, "lambda_scd": 0.0, "beta": 0.0},
    ),
}


def stage_budgets(curriculum: Curriculum, env_id: str, n_timesteps: int | None = None) -> tuple[int, ...]:
    """Agent-steps of each stage, stage 1 (on ``first_env``) first, for a budget of ``n_timesteps``
    agent-steps on ``env_id`` (default: its hyperparameter file's), split by episodes."""
    budget = int(n_timesteps or build_experiment(curriculum.algo, env_id).n_timesteps)
    config, first = make_config(env_id), make_config(curriculum.first_env, **(curriculum.first_env_kwargs or {}))
    episode = config.max_steps * config.n_uavs
    first_episodes = round(curriculum.first_share * budget / episode)
    stages = [first_episodes * first.max_steps * first.n_uavs]
    played = first_episodes * episode
    if curriculum.rehearsal is not None:
        rehearsal = make_config(env_id, **curriculum.rehearsal)
        rehearsal_episodes = round(curriculum.rehearsal_share * budget / episode)
        stages.append(rehearsal_episodes * rehearsal.max_steps * rehearsal.n_uavs)
        played += rehearsal_episodes * episode
    return (*stages, budget - played)

"""Curricula across presets, as ``compare`` trains them: stage 1 on an easier preset, stage 2 on the
preset itself with its actor started from stage 1's (``sb3-roundup train --init-actor``) and its
critic fresh (``critic_warmup``). The two stages together keep the preset's budget in episodes
(the paper's 2000 episodes of 200 steps), so that a curriculum run is compared with a plain one
on the same number of episodes; the evaluation is always on the preset itself.
"""

from __future__ import annotations

from dataclasses import dataclass

from sb3_roundup.env.config import make_config
from sb3_roundup.zoo.hyperparams import build_experiment


@dataclass(frozen=True)
class Curriculum:
    """:param algo: the algorithm of both stages.
    :param first_env: stage 1's preset.
    :param first_share: the share of the preset's episodes that stage 1 plays.
    :param critic_warmup: stage 2's gradient steps that train only the fresh critic under the
        transferred actor.
    :param actor_anchor: stage 2's weight of the distance from the transferred actor's actions in
        the actor loss (the ``actor_anchor`` hyperparameter; 0 leaves it out)."""

    algo: str
    first_env: str
    first_share: float
    critic_warmup: int
    actor_anchor: float = 0.0

    def stage_two_hyperparams(self) -> dict[str, float]:
        """The ``-params`` overrides of stage 2."""
        anchor = {"actor_anchor": self.actor_anchor} if self.actor_anchor > 0 else {}
        return {"critic_warmup": self.critic_warmup, **anchor}


CURRICULA: dict[str, Curriculum] = {
    # A quarter of the episodes on roundup-4v1 (500 of 2000: 400,000 agent-steps, where GCMSA's
    # recipe solves 4v1), then the rest on the preset, where GCMSA from scratch learns nothing on
    # roundup-6v2. Without the anchor the fine-tuned actor collapses once it trains; with it (5.0)
    # it holds what it brought (docs/results.md, "roundup-6v2").
    "gcmsa-curriculum": Curriculum("gcmsa", "roundup-4v1", 0.25, 6000, actor_anchor=5.0),
}


def stage_budgets(curriculum: Curriculum, env_id: str, n_timesteps: int | None = None) -> tuple[int, int]:
    """Agent-steps of stage 1 (on ``first_env``) and stage 2 (on ``env_id``) for a budget of
    ``n_timesteps`` agent-steps on ``env_id`` (default: its hyperparameter file's), split by episodes."""
    budget = n_timesteps or build_experiment(curriculum.algo, env_id).n_timesteps
    config, first = make_config(env_id), make_config(curriculum.first_env)
    first_episodes = round(curriculum.first_share * budget / (config.max_steps * config.n_uavs))
    return first_episodes * first.max_steps * first.n_uavs, int(budget) - first_episodes * config.max_steps * config.n_uavs

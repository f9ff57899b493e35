"""MADDPG, the paper's baseline (Eq. 3-5), as an SB3 off-policy algorithm."""

from __future__ import annotations

from typing import ClassVar

from stable_baselines3.common.policies import BasePolicy

from sb3_roundup.algorithms.base import CentralisedOffPolicyAlgorithm
from sb3_roundup.policies.maddpg import MADDPGPolicy


class MADDPG(CentralisedOffPolicyAlgorithm):
    """Multi-Agent Deep Deterministic Policy Gradient with parameter sharing.

    Paper: "Multi-Agent Actor-Critic for Mixed Cooperative-Competitive Environments", Lowe et al.,
    NeurIPS 2017, https://arxiv.org/abs/1706.02275 (Eq. 3-5 of Wei & Wei, Drones 2024).
    Original implementation: https://github.com/openai/maddpg

    One MLP actor mu(o_i) serves every agent; one MLP critic Q_i(o_i, a_i, o_others, a_others),
    agent-centred (agent i's own observation and action first, the others nearest first), serves
    every agent i, as each agent's own critic does in the original; the replay buffer stores and
    samples whole arenas. The defaults add
    TD3's twin critics, target smoothing and delayed actor updates, as GCMSA's do, so the two are
    compared on the same footing; ``n_critics=1`` (in ``policy_kwargs``), ``target_policy_noise=0``
    and ``policy_delay=1`` give the original algorithm.

    :param policy: ``"MlpPolicy"`` or a :class:`MADDPGPolicy` subclass.
    :param env: a VecEnv from :func:`sb3_roundup.make_vec_env` (either backend).
    :param learning_rate: Adam learning rate for actor and critic (Table 2: 0.001).
    :param buffer_size: replay capacity in agent-steps.
    :param learning_starts: agent-steps of uniform random play before learning.
    :param batch_size: joint transitions (whole arenas) per gradient step.
    :param tau: Polyak coefficient of the target networks.
    :param gamma: discount factor (Table 2: 0.95).
    :param train_freq: update every ``train_freq`` VecEnv steps (or ``(n, "episode")``).
    :param gradient_steps: gradient steps per update.
    :param action_noise: exploration noise; ``None`` means Gaussian with std ``exploration_noise``.
    :param exploration_noise: std of the default Gaussian exploration noise on actions in [-1, 1].
    :param policy_delay: critic updates per actor and target update.
    :param target_policy_noise: std of the noise on target actions (target policy smoothing; 0 turns it off).
    :param target_noise_clip: clip of that noise.
    :param max_grad_norm: gradient norm clip for actor and critic (``None``: no clipping).
    :param critic_warmup: the first ``critic_warmup`` gradient steps train only the critic (and its
        target), so that an actor started from another model (``sb3-roundup train --init-actor``) is
        not steered by a critic that has not learned yet. 0 (the default) trains both from the start.
    :param actor_anchor: weight of the mean squared distance between the actor's actions and those of
        a frozen copy of the actor the run started from (its ``--init-actor``), added to the actor
        loss, as TD3+BC adds its behaviour cloning term: it keeps a transferred actor near what it
        could do while a fresh critic is still wrong. 0 (the default) adds nothing.
    :param actor_anchor_steps: gradient steps after ``critic_warmup`` over which ``actor_anchor``
        falls linearly to 0 (0: it stays constant).
    :param n_steps: steps of reward summed in each TD target (n-step returns, as SB3's ``n_steps``
        for TD3 and SAC), bootstrapping with ``gamma ** n`` from the n-th next observation, or
        sooner where the episode ends. 1 (the default) is the one-step target.
    :param stats_window_size: episodes averaged in the rollout logs.
    :param tensorboard_log: tensorboard log folder.
    :param policy_kwargs: extra policy arguments (``net_arch``, ``n_critics``, ...).
    :param verbose: 0 silent, 1 training logs.
    :param seed: random seed.
    :param device: torch device.
    :param _init_setup_model: build the networks at construction (``load`` passes False).
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": MADDPGPolicy, "MADDPGPolicy": MADDPGPolicy}

# A quarter of the episodes on roundup-4v1, a quarter on the preset in roundup-4v1's 2.5 km arena
# (actor carried, anchored), then the rest on the preset itself, continuing that whole model
# (critic, replay buffer and anchor included).
description: "gcmsa, roundup-4v1, then the preset in a 2.5 km arena, then the preset"
kind: trained
algo: gcmsa
stages:
  - env: roundup-4v1
    share: 0.25
  - share: 0.25
    start: actor
    env_kwargs: {arena_size: 2500.0}
    hyperparams: {critic_warmup: 3000, actor_anchor: 0.3}
  - start: model

# MAPPO with four times the arenas and the minibatch of its block (256 arenas, 3,200 arena-steps)
# and a team reward for new ground searched while a target is still unknown (reward_coverage, a
# whole sweep of the arena worth one target rounded up), in every stage. Half of the episodes on
# roundup-4v1 in the two-target presets' 4 km arena, then the preset itself (actor and its spread
# carried, value fresh), with the full observation (no view). The scoring is on the preset, with
# its own reward.
description: "mappo, 256 arenas, a reward for ground searched; half the episodes on roundup-4v1 in a 4 km arena, then the preset"
kind: trained
algo: mappo
hyperparams: {n_envs: 256, batch_size: 3200}
stages:
  - env: roundup-4v1
    share: 0.5
    env_kwargs: {arena_size: 4000.0, reward_coverage: 10.0}
  - start: actor
    env_kwargs: {reward_coverage: 10.0}

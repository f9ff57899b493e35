# mappo-open-search with the team's searched ground in every UAV's observation (observe_search), in
# both stages and so at play time: the record of where the team has looked, which detection already
# shares, that a policy without memory cannot keep itself. Scored on the preset with that
# observation and the preset's own reward and arena.
description: "mappo-open-search, with the team's searched ground in the observation"
kind: trained
algo: mappo
hyperparams: {n_envs: 256, batch_size: 3200}
stages:
  - env: roundup-4v1
    share: 0.5
    env_kwargs: {arena_size: 4000.0, reward_coverage: 10.0, observe_search: true}
  - start: actor
    env_kwargs: {reward_coverage: 10.0, observe_search: true}

# gcmsa-rehearsal's stages for MAPPO: a quarter of the episodes on roundup-4v1, a quarter on the
# preset in roundup-4v1's 2.5 km arena (actor and its spread carried, value fresh), then the rest on
# the preset itself, continuing that whole model (actor, value and its normaliser). The full
# observation throughout, no view. GCMSA's stage-2 settings (critic warm-up, actor anchor) have no
# MAPPO counterpart: its value learns alongside its actor from the first rollout.
description: "mappo, roundup-4v1, then the preset in a 2.5 km arena, then the preset"
kind: trained
algo: mappo
stages:
  - env: roundup-4v1
    share: 0.25
  - share: 0.25
    start: actor
    env_kwargs: {arena_size: 2500.0}
  - start: model

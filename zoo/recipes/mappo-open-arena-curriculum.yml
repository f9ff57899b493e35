# Half of the episodes on roundup-4v1 in the two-target presets' 4 km arena, then the preset itself
# (actor and its spread carried, value fresh), with the full observation (no view). Every recipe
# that starts in the 2.5 km arena (mappo-curriculum, mappo-rehearsal) loses most of what it learnt
# when the arena grows to 4 km, where walls are far and a target must be closed in the open: this
# one learns the one-target roundup in that arena first.
description: "mappo, half the episodes on roundup-4v1 in a 4 km arena, then the preset (actor carried)"
kind: trained
algo: mappo
stages:
  - env: roundup-4v1
    share: 0.5
    env_kwargs: {arena_size: 4000.0}
  - start: actor

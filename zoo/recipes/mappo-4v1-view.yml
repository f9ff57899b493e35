# Table 3, zero-shot: trained on roundup-4v1 for the whole two-target preset's budget in episodes
# (2000 episodes: 1.6M agent-steps), then played on the preset through the reduction view.
description: "mappo, 4v1 actor + view as-4v1"
kind: trained
algo: mappo
presets: [roundup-6v2, roundup-8v2]
stages:
  - env: roundup-4v1
    share: 1.0
# Stage 1's final actor, or its actor averaged over the checkpoints from this share of its budget
# on: the same field, chosen the same way (on validation episodes) for every 4v1-view recipe
# (docs/results.md, "Choosing the actor of rows (b)").
average_from: 0.5
view: as-4v1

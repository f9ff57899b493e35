# Table 3, zero-shot: gcmsa-4v1-view without the consistency losses.
description: "gcmsa without consistency, 4v1 actor + view as-4v1"
kind: trained
algo: gcmsa
presets: [roundup-6v2, roundup-8v2]
hyperparams: {alpha: 0.0, lambda_scd: 0.0, beta: 0.0}
stages:
  - env: roundup-4v1
    share: 1.0
# As in gcmsa-4v1-view (the same field, chosen the same way).
average_from: 0.75
view: as-4v1

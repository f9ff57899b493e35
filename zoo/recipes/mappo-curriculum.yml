# A quarter of the preset's episodes on roundup-4v1, the rest on the preset itself, with the full
# observation (no view): stage 2's actor starts from stage 1's, with its learned spread
# (``log_std``), and its centralised value starts fresh. MAPPO's attention encoders do not depend
# on the team's or the targets' count, so the roundup-4v1 actor acts on the larger preset as it is.
description: "mappo, a quarter of the episodes on roundup-4v1, then the preset (actor carried)"
kind: trained
algo: mappo
stages:
  - env: roundup-4v1
    share: 0.25
  - start: actor

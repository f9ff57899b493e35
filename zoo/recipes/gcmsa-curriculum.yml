# A quarter of the preset's episodes on roundup-4v1, the rest on the preset: stage 2's actor starts
# from stage 1's (its critic fresh, trained alone for critic_warmup gradient steps) and is kept near
# the actions it brought (actor_anchor).
description: "gcmsa, a quarter of the episodes on roundup-4v1, then the preset (actor carried, anchored)"
kind: trained
algo: gcmsa
stages:
  - env: roundup-4v1
    share: 0.25
  - start: actor
    hyperparams: {critic_warmup: 6000, actor_anchor: 5.0}

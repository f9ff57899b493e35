# gcmsa-rehearsal with the consistency losses off in the stages that build a model (the last stage
# continues stage 2's model, and so its hyperparameters).
description: "gcmsa without consistency, roundup-4v1, then the preset in a 2.5 km arena, then the preset"
kind: trained
algo: gcmsa
hyperparams: {alpha: 0.0, lambda_scd: 0.0, beta: 0.0}
stages:
  - env: roundup-4v1
    share: 0.25
  - share: 0.25
    start: actor
    env_kwargs: {arena_size: 2500.0}
    hyperparams: {critic_warmup: 3000, actor_anchor: 0.3}
  - start: model

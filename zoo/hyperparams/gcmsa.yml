# GCMSA on the roundup presets (rl-baselines3-zoo format; step counts are agent-steps).
# The default block is the first recipe, as measured in docs/algorithms.md (benchmarks/easy_learning.py
# --setting full); roundup-3v1 is tuned, with the same tuner and budget as MADDPG and TD3
# (docs/results.md, "Tuning"), and the other presets take its block untuned. n_timesteps is the
# paper's budget, 2000 episodes of 200 steps x N UAVs.
default:
  policy: MlpPolicy
  n_envs: 8
  learning_rate: !!float 1e-3
  learning_starts: 5000
  batch_size: 256
  gamma: 0.95
  tau: 0.01
  alpha: 0.5
  lambda_scd: 0.2
  beta: 0.8
  policy_kwargs: "dict(embed_dim=64, net_arch=[128], n_heads=4, latent_dim=8)"
roundup-3v1:
  # Found by the Optuna study results/tuning/gcmsa/optuna/gcmsa_roundup-3v1 (8 trials of 300,000
  # agent-steps, tuning n_envs, learning_rate, batch_size, gamma, noise_std; the paper's alpha,
  # lambda, beta kept): trial 5, success 0.96 over 50 held-out episodes at 300k (the next best 0.90
  # and 0.74; the first recipe's 1e-3 / 256 / 0.95 reached 0.66 at 300k in its 1.2M run). TD3's
  # best setting, enqueued as trial 8, scored 0.98, one episode more: kept at trial 5, which is
  # also MADDPG's best, so that both train with identical hyperparameters (docs/results.md).
  n_timesteps: !!float 1.2e6
  learning_rate: !!float 1.955e-3
  batch_size: 512
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.187
roundup-4v1:
  n_timesteps: !!float 1.6e6
  # Not tuned here: roundup-3v1's block, transferred (the same for GCMSA and MADDPG).
  n_envs: 8
  learning_rate: !!float 1.955e-3
  batch_size: 512
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.187
roundup-6v2:
  n_timesteps: !!float 2.4e6
  # Not tuned here: roundup-3v1's block, transferred (the same for GCMSA and MADDPG).
  # From scratch this block learns nothing here in the budget. The shipped model is the curriculum
  # gcmsa-zero-shot-averaged-late instead (`sb3-roundup compare gcmsa-zero-shot-averaged-late --env roundup-6v2`):
  # the budget's 2000 episodes on roundup-4v1, the mean of that run's actors over its last quarter
  # shown this preset as a roundup-4v1, four UAVs at most after a target while the other is unfound
  # (docs/results.md, "One actor for the second half of stage 1").
  n_envs: 8
  learning_rate: !!float 1.955e-3
  batch_size: 512
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.187
roundup-8v2:
  n_timesteps: !!float 3.2e6
  # Not tuned here: roundup-3v1's block, transferred (the same for GCMSA and MADDPG).
  # From scratch this block learns nothing here in the budget. The shipped model is the curriculum
  # gcmsa-zero-shot-averaged instead (`sb3-roundup compare gcmsa-zero-shot-averaged --env roundup-8v2`):
  # the budget's 2000 episodes on roundup-4v1, the mean of that run's actors over its second half
  # shown this preset as a roundup-4v1, four UAVs at most after a target while the other is unfound
  # (docs/results.md, "One actor for the second half of stage 1").
  n_envs: 8
  learning_rate: !!float 1.955e-3
  batch_size: 512
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.187

algo: gcmsa
env: roundup-4v1
n_timesteps: 1600000
seed: 1
log_folder: results
hyperparams:
  policy_kwargs: dict(embed_dim=64, net_arch=[128], n_heads=4, latent_dim=8, nearest_target_only=True)
env_kwargs:
  n_targets: 2
hyperparams_folder: null
eval_freq: 160000
eval_episodes: 50
n_eval_envs: 50
save_freq: 100000
save_replay_buffer: true
trained_agent: null
init_actor: null
tensorboard_log: null
progress: false
device: cpu
torch_threads: 1
verbose: 1
uuid: false

algo: gcmsa
env: roundup-6v2
n_timesteps: 1200000
seed: 1
log_folder: results/nearest-target
hyperparams:
  critic_warmup: 6000
  actor_anchor: 0.3
  policy_kwargs: dict(embed_dim=64, net_arch=[128], n_heads=4, latent_dim=8, nearest_target_only=True)
env_kwargs: {}
hyperparams_folder: null
eval_freq: 120000
eval_episodes: 50
n_eval_envs: 50
save_freq: 100000
save_replay_buffer: true
trained_agent: null
init_actor: zoo/models/gcmsa/roundup-4v1/model.zip
tensorboard_log: null
progress: false
device: cpu
torch_threads: 1
verbose: 1
uuid: false

algo: gcmsa
env: roundup-6v2
n_timesteps: 600000
seed: 0
log_folder: results/focus
hyperparams:
  critic_warmup: 3000
  actor_anchor: 0.3
env_kwargs:
  arena_size: 2500.0
  shaping_focus: nearest
hyperparams_folder: null
eval_freq: 100000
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

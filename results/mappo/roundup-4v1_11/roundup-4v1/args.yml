algo: mappo
env: roundup-4v1
n_timesteps: 2400000
seed: 0
log_folder: /work/main/results
hyperparams:
  n_envs: 256
  batch_size: 3200
env_kwargs:
  arena_size: 4000.0
  reward_coverage: 10.0
  observe_search: true
hyperparams_folder: null
eval_freq: 240000
eval_episodes: 50
n_eval_envs: 50
save_freq: 50000
save_replay_buffer: true
trained_agent: null
init_actor: null
tensorboard_log: null
progress: null
device: cpu
torch_threads: 1
verbose: 1
uuid: false

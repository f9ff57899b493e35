algo: mappo
env: roundup-6v2
n_timesteps: 3600000
seed: 0
log_folder: /work/main/results
hyperparams:
  n_envs: 256
  batch_size: 3200
env_kwargs:
  reward_coverage: 10.0
  observe_search: true
hyperparams_folder: null
eval_freq: 360000
eval_episodes: 50
n_eval_envs: 50
save_freq: 50000
save_replay_buffer: true
trained_agent: null
init_actor: /work/main/results/mappo/roundup-4v1_11/roundup-4v1.zip
tensorboard_log: null
progress: null
device: cpu
torch_threads: 1
verbose: 1
uuid: false

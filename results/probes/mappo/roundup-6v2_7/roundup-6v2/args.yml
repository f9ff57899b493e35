algo: mappo
env: roundup-6v2
n_timesteps: 2400000
seed: 0
log_folder: results/probes
hyperparams:
  n_envs: 256
  batch_size: 3200
  learning_rate: 0.0001
env_kwargs:
  reward_coverage: 10.0
hyperparams_folder: null
eval_freq: 240000
eval_episodes: 50
n_eval_envs: 50
save_freq: 400000
save_replay_buffer: true
trained_agent: null
init_actor: results/probes/mappo/roundup-4v1_7/roundup-4v1.zip
tensorboard_log: null
progress: null
device: cpu
torch_threads: 1
verbose: 1
uuid: false

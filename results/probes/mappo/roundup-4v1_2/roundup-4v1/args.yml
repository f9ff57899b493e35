algo: mappo
env: roundup-4v1
n_timesteps: 4000000
seed: 0
log_folder: results/probes
hyperparams:
  gamma: 0.995
env_kwargs:
  arena_size: 4000.0
hyperparams_folder: null
eval_freq: 400000
eval_episodes: 50
n_eval_envs: 50
save_freq: 400000
save_replay_buffer: true
trained_agent: null
init_actor: null
tensorboard_log: null
progress: null
device: cpu
torch_threads: 1
verbose: 1
uuid: false

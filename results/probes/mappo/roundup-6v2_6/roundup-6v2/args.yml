algo: mappo
env: roundup-6v2
n_timesteps: 0
seed: 0
log_folder: /work/main/results/probes
hyperparams:
  n_envs: 256
  batch_size: 3200
env_kwargs:
  observe_search: true
hyperparams_folder: null
eval_freq: 25000
eval_episodes: 50
n_eval_envs: 50
save_freq: 50000
save_replay_buffer: true
trained_agent: null
init_actor: /work/main/results/probes/mappo/roundup-4v1_8/roundup-4v1.zip
tensorboard_log: null
progress: null
device: cpu
torch_threads: 1
verbose: 1
uuid: false

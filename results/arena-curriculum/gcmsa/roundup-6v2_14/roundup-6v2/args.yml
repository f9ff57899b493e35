algo: gcmsa
env: roundup-6v2
n_timesteps: 600000
seed: 0
log_folder: results/arena-curriculum
hyperparams:
  alpha: 0.0
  lambda_scd: 0.0
  beta: 0.0
  critic_warmup: 3000
  actor_anchor: 0.3
env_kwargs:
  arena_size: 2500.0
hyperparams_folder: null
eval_freq: 100000
eval_episodes: 50
n_eval_envs: 50
save_freq: 100000
save_replay_buffer: true
trained_agent: null
init_actor: results/arena-curriculum/gcmsa/roundup-4v1_4/roundup-4v1.zip
tensorboard_log: null
progress: false
device: cpu
torch_threads: 1
verbose: 1
uuid: false

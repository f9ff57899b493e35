success_rate: 0.18
timesteps: 1215744

success_rate: 0.46
timesteps: 0

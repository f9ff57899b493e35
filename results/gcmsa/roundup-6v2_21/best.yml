success_rate: 0.84
timesteps: 0

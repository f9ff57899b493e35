success_rate: 0.38
timesteps: 641024

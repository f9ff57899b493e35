success_rate: 0.7
timesteps: 1120000

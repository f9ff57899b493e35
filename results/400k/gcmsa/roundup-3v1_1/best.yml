success_rate: 0.96
timesteps: 400008

success_rate: 0.24
timesteps: 800064

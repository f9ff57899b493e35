success_rate: 0.48
timesteps: 1600512

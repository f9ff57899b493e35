success_rate: 0.48
timesteps: 2000640

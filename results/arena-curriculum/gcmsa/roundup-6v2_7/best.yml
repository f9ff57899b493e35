success_rate: 0.86
timesteps: 500160

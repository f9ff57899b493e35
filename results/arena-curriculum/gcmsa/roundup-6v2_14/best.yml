success_rate: 0.92
timesteps: 500160

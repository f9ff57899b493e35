success_rate: 0.56
timesteps: 2408448

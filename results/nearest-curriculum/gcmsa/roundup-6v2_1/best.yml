success_rate: 0.26
timesteps: 360000

success_rate: 0.16
timesteps: 120192

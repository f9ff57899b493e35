success_rate: 0.76
timesteps: 2406400

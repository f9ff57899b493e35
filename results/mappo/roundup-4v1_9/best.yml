success_rate: 0.62
timesteps: 2406400

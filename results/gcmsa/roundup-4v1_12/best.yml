success_rate: 0.62
timesteps: 800000

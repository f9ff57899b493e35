success_rate: 0.12
timesteps: 1080576

success_rate: 0.64
timesteps: 1601536

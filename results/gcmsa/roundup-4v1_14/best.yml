success_rate: 0.72
timesteps: 1200032

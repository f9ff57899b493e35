success_rate: 0.14
timesteps: 360192

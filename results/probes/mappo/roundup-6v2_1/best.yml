success_rate: 0.0
timesteps: 241152

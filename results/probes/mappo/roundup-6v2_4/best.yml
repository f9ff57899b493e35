success_rate: 0.28
timesteps: 241152

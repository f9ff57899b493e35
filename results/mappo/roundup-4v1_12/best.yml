success_rate: 0.68
timesteps: 1925120

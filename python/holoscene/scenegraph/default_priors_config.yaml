priors:
  smoothing: 1.0
  unseen_probability: 0.5
sim_seeds:
- 100000
- 100300
sim_rooms: 3

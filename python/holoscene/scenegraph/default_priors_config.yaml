priors:
  smoothing: 1.0
  unseen_probability: 0.5
  min_instance_probability: 0.01
sim_seeds:
- 100000
- 100300
sim_rooms: 3

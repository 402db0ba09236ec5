# Sanity floor: a random reachable frontier (seeded by planner.random_seed and the episode id).
agent:
  name: random-frontier
planner:
  selection: random
reflection:
  enabled: false
  episodic_memory: false

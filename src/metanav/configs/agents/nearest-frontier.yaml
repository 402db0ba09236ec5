# Sanity floor: always the nearest reachable frontier; no scoring call, no reflection.
agent:
  name: nearest-frontier
planner:
  selection: nearest
reflection:
  enabled: false
  episodic_memory: false

# 3D-Mem-like baseline (Table 7): a scoring call at every step, greedy choice, no reflection, no memory.
agent:
  name: stepwise-vlm
planner:
  selection: greedy
  replan_interval: 1
  gamma: 0.0
reflection:
  enabled: false
  episodic_memory: false

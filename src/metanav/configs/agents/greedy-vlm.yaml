# Table 5 "w/o unified scoring function": f* = argmax s_sem (no geometric cost, no episodic penalty).
agent:
  name: greedy-vlm
planner:
  selection: greedy

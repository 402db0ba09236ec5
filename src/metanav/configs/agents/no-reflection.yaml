# Table 5 "w/o reflection": D3 off (no stagnation detection, no reflection call); D2 unchanged.
agent:
  name: no-reflection
reflection:
  enabled: false

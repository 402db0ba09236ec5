# Table 5 "w/o spatial memory construction": the map is rebuilt from the current step's views only.
agent:
  name: no-spatial-memory
  spatial_memory: false

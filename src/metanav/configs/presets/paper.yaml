# The paper's setting (§4.1): 1280x1280 RGB-D, 120 deg HFOV, camera 1.5 m high pitched 30 deg down,
# <= 1.0 m per step, 50 steps per subtask, N_replan 3, K 5, VLM images at 360x360.
sensor:
  width: 1280
  height: 1280
  hfov_deg: 120.0
  height_m: 1.5
  tilt_deg: -30.0
  max_step_m: 1.0
agent:
  max_steps: 50
planner:
  replan_interval: 3
reflection:
  buffer_size: 5
reasoning:
  image_size: 360

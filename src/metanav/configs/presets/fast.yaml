# The embedded benchmark's default: the paper's optics at 320x320 (see SensorConfig's docstring).
sensor:
  width: 320
  height: 320

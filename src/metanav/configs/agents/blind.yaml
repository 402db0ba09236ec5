# OpenEQA's blind baseline: answers each EQA question from its wording alone, with zero steps and
# an empty map (agent/blind.py). Navigation goals just stop. The floor EQA numbers are read against.
agent:
  name: blind
reflection:
  enabled: false
  episodic_memory: false

# Table 5 "w/o episodic memory": reflection stays on but gets no B_st and no S_lt (and no summaries are
# made); the footprints P_visited still feed the episodic penalty of D2.
agent:
  name: no-episodic-memory
reflection:
  episodic_memory: false

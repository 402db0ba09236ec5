# Table 5 "w/o long-term summary": no LLM summarization; B_st is a sliding window of the K newest entries.
agent:
  name: no-summary
reflection:
  summarize: false

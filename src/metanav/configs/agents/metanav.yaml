# The full MetaNav agent (paper Table 5, first row).
agent:
  name: metanav

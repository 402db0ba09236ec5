"""MetaNav: a training-free vision-language navigation agent that stops wandering.

The package is laid out after the paper's three designs:

* ``metanav.mapping``    — D1 spatial memory (three-state voxel map, frontiers, semantic map)
* ``metanav.planning``   — D2 history-aware heuristic planning (utility U, episodic penalty)
* ``metanav.reflection`` — D3 reflection and correction (episodic memory, stagnation, reflector)

around swappable backends (``perception``, ``reasoning``, ``envs``) and the evaluation harness.
The agent code never imports ``metanav.sim``: only ``metanav.envs`` may.
"""

__version__ = "0.1.0"

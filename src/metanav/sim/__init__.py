"""The embedded simulator: seeded procedural houses, ray-cast RGB-D + instance views, a navigable map
with geodesic distances, and episodes in the real benchmarks' formats.

Modules: ``vocabulary`` (categories, synonyms, room priors, shape recipes from ``data/vocabulary.json``),
``house`` (a package: ``generate_house`` and the house types; a module per pass — ``layout``,
``openings``, ``furnishing``, ``passability``), ``meshes`` (triangle meshes from primitives), ``render``
(``Renderer``), ``navigation`` (``NavMap``), ``world`` (a house with its renderer and map, cached),
``goals`` (view points, descriptions, image goals), ``episodes`` (``make_episodes``, file writing),
``export`` (GLB export), ``demo_pictures`` (``write_scene_pictures``). Only ``metanav.envs`` and the
evaluation harness may import this package — never the agent (DESIGN §5).
"""

"""Episodes for the embedded houses, written in the real benchmarks' file formats.

The generator produces exactly what the real releases contain (DESIGN §3), so one loader code path
(the loaders in ``metanav.benchmarks``) turns both into :class:`~metanav.types.Episode`:

* **GOAT-Bench** content file ``{"episodes": [...], "goals": {...}}``: 5–10 tasks per episode mixing
  ``[category, "object", null]``, ``[category, "description", object_id]`` and
  ``[category, "image", object_id, index]``; goals keyed ``"seed-00042_<category>"`` with view points,
  ``lang_desc`` and ``image_goals``; quaternions (x, y, z, w).
* **HM3D-OVON** content file ``{"episodes": [...], "goals_by_category": {...}}``: one object category per
  episode with ``info{geodesic_distance, euclidean_distance}``; the ``synonyms`` split asks for a
  synonym of the category (the semantic sensor still says the canonical name, as in
  ``val_seen_synonyms``).
* **A-EQA** list of ``{question, answer, category, question_id, episode_history, position, rotation
  (w, x, y, z), object_id, class}`` plus ``scene_id`` and ``reference_path_length`` (metres, the
  shortest path to where the answer can be seen, for LLM-SPL).

Every goal is checked reachable (finite geodesic from the start) and the files are deterministic for a
seed: house ``k`` of generator seed ``s`` is house seed ``s * 1000 + k``, so the houses of different
seeds (development vs. report) never overlap.
"""

from __future__ import annotations

import gzip
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from metanav.benchmarks.aeqa import parse_aeqa
from metanav.benchmarks.goat import parse_goat_content
from metanav.benchmarks.ovon import parse_ovon
from metanav.geometry import quat_from_yaw
from metanav.sim.eqa_questions import AnswerBalancer, HouseQuestions
from metanav.sim.goals import ViewPoint, distinct_descriptions, image_goals, view_points
from metanav.sim.house import ObjectInstance, scene_id_for_seed
from metanav.sim.world import World, world_for_config
from metanav.types import Episode, ImageGoalCamera

BENCHMARKS = ("goat", "ovon", "ovon_synonyms", "eqa")
_ALIASES = {"aeqa": "eqa", "a-eqa": "eqa", "ovon-synonyms": "ovon_synonyms", "ovon_val_seen_synonyms": "ovon_synonyms"}
_CODES = {"goat": 1, "ovon": 2, "ovon_synonyms": 3, "eqa": 4}
HOUSES_PER_SEED = 1000
DATASET_CONFIG = "embedded"


def canonical_benchmark(name: str) -> str:
    key = str(name).strip().lower()
    key = _ALIASES.get(key, key)
    if key not in BENCHMARKS:
        raise ValueError(f"unknown embedded benchmark {name!r}; choose one of: {', '.join(BENCHMARKS)} (or aeqa)")
    return key


def house_seeds(seed: int, num_houses: int) -> list[int]:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"episode seed must be a non-negative integer, got {seed!r}")
    if num_houses > HOUSES_PER_SEED:
        raise ValueError(f"at most {HOUSES_PER_SEED} houses per seed, asked for {num_houses}")
    return [int(seed) * HOUSES_PER_SEED + k for k in range(num_houses)]


def _r(values: Any, nd: int = 5) -> Any:
    if isinstance(values, (float, np.floating)):
        return round(float(values), nd)
    return [round(float(v), nd) for v in values]


def _xyzw(wxyz: np.ndarray) -> list[float]:
    w, x, y, z = (float(v) for v in wxyz)
    return _r([x, y, z, w])


# --------------------------------------------------------------------------------------------------
# per-house goal information (computed lazily, once per instance)
# --------------------------------------------------------------------------------------------------


@dataclass
class _Goals:
    """Goal data of one house. View points and image goals depend only on the house, the instance and
    the settings (image goals draw from their own generator seeded by house and instance), so they
    are cached on the world and the episode generator's random stream never depends on the cache."""

    world: World
    config: Any  # MetaNavConfig

    def _vp_params(self) -> tuple:
        s = self.config.sim
        return (s.view_point_max_distance_m, s.view_point_spacing_m, self.config.sensor.height_m, s.max_view_points)

    def view_points(self, obj: ObjectInstance) -> list[ViewPoint]:
        params = self._vp_params()
        key = ("view_points", obj.instance_id, params)
        if key not in self.world.cache:
            self.world.cache[key] = view_points(self.world, obj, *params)
        return self.world.cache[key]

    def image_goals(self, obj: ObjectInstance) -> list[ImageGoalCamera]:
        s = self.config.sim
        params = (s.image_goal_size, s.image_goal_hfov_min_deg, s.image_goal_hfov_max_deg)
        key = ("image_goals", obj.instance_id, params, self._vp_params())
        if key not in self.world.cache:
            rng = np.random.default_rng([self.world.house.seed, obj.instance_id, 0x1A6])
            self.world.cache[key] = image_goals(
                self.world, obj, rng, s.image_goal_size, (s.image_goal_hfov_min_deg, s.image_goal_hfov_max_deg)
            )
        return self.world.cache[key]

    def description(self, obj: ObjectInstance) -> tuple[str, bool]:
        """(lang_desc, unique among the category's goal instances)."""
        key = ("description", obj.instance_id, self._vp_params())
        if key not in self.world.cache:
            same = self.valid().get(obj.category, [obj])
            for iid, value in distinct_descriptions(self.world, same).items():
                self.world.cache[("description", iid, self._vp_params())] = value
        return self.world.cache[key]

    def valid(self) -> dict[str, list[ObjectInstance]]:
        """Category → instances that have at least one view point (reachable goals)."""
        out: dict[str, list[ObjectInstance]] = {}
        for obj in self.world.house.objects:
            if self.view_points(obj):
                out.setdefault(obj.category, []).append(obj)
        return dict(sorted(out.items()))

    def goal_points(self, objs: list[ObjectInstance]) -> list[np.ndarray]:
        return [vp.position for o in objs for vp in self.view_points(o)]

    def goal_entry(self, obj: ObjectInstance, with_images: bool, category_name: str | None = None) -> dict[str, Any]:
        entry: dict[str, Any] = {
            "object_category": category_name or obj.category,
            "object_id": obj.object_id,
            "position": _r(obj.position),
            "view_points": [
                {"agent_state": {"position": _r(vp.position), "rotation": _xyzw(vp.rotation_wxyz)}, "iou": _r(vp.iou)}
                for vp in self.view_points(obj)
            ],
            "children_object_categories": [],
            "lang_desc": self.description(obj)[0],
        }
        if with_images:
            entry["image_goals"] = [
                {
                    "position": _r(c.position), "rotation": _xyzw(c.rotation), "hfov": _r(c.hfov_deg, 2),
                    "image_dimensions": [c.height, c.width], "frame_coverage": _r(c.frame_coverage or 0.0),
                    "object_coverage": _r(c.object_coverage or 0.0),
                }
                for c in self.image_goals(obj)
            ]
        return entry


def _start(goals: _Goals, rng: np.random.Generator, targets: list[np.ndarray]) -> tuple[np.ndarray, float, float]:
    """A navigable start at least ``min_start_distance_m`` (geodesic) from the targets, else the
    farthest of the tries. Returns (position, yaw, geodesic distance)."""
    nav = goals.world.navmap
    points = nav.navigable_points()
    best: tuple[np.ndarray, float, float] | None = None
    for _ in range(40):
        p = points[int(rng.integers(len(points)))]
        d = nav.geodesic_distance(p, targets)
        if not math.isfinite(d):
            continue
        yaw = float(rng.uniform(-math.pi, math.pi))
        if best is None or d > best[2]:
            best = (p, yaw, d)
        if d >= goals.config.sim.min_start_distance_m:
            return p, yaw, d
    if best is None:
        raise RuntimeError(f"house {goals.world.house.seed}: no start can reach the goals")
    return best


# --------------------------------------------------------------------------------------------------
# GOAT-Bench
# --------------------------------------------------------------------------------------------------


def goat_content(world: World, config: Any, num_episodes: int, rng: np.random.Generator) -> dict[str, Any]:
    goals = _Goals(world, config)
    valid = goals.valid()
    cats = list(valid)
    multi = [c for c in cats if len(valid[c]) >= 2]
    scene = world.house.scene_id
    episodes, used, imaged = [], set(), set()
    s = config.sim
    for e in range(num_episodes):
        n_tasks = int(rng.integers(s.goat_min_subtasks, s.goat_max_subtasks + 1))
        tasks: list[list[Any]] = []
        while len(tasks) < n_tasks:
            kind = str(rng.choice(["object", "description", "image"], p=[0.4, 0.3, 0.3]))
            pool = multi if kind != "object" and multi and rng.random() < 0.6 else cats
            cat = pool[int(rng.integers(len(pool)))]
            obj = valid[cat][int(rng.integers(len(valid[cat])))]
            if kind == "image" and not goals.image_goals(obj):
                kind = "description"
            if kind == "description" and not goals.description(obj)[1]:
                kind = "object"  # two instances would read the same: not a fair description goal
            task: list[Any] = [cat, kind, None if kind == "object" else obj.object_id]
            if kind == "image":
                task.append(int(rng.integers(len(goals.image_goals(obj)))))
                imaged.add(obj.instance_id)
            if tasks and tasks[-1][:3] == task[:3]:
                continue
            tasks.append(task)
            used.add(cat)
        first = valid[tasks[0][0]] if tasks[0][1] == "object" else [world.house.object_by_instance(_iid(world, tasks[0][2]))]
        pos, yaw, _ = _start(goals, rng, goals.goal_points(first))
        episodes.append({
            "episode_id": f"{world.house.seed:05d}-{e}",
            "scene_id": scene,
            "scene_dataset_config": DATASET_CONFIG,
            "start_position": _r(pos),
            "start_rotation": _xyzw(quat_from_yaw(yaw)),
            "tasks": tasks,
        })
    basename = scene.split("/")[-1]
    table = {
        f"{basename}_{cat}": [goals.goal_entry(o, with_images=o.instance_id in imaged) for o in valid[cat]]
        for cat in sorted(used)
    }
    return {"episodes": episodes, "goals": table}


def _iid(world: World, object_id: str) -> int:
    for o in world.house.objects:
        if o.object_id == object_id:
            return o.instance_id
    raise KeyError(object_id)


# --------------------------------------------------------------------------------------------------
# HM3D-OVON
# --------------------------------------------------------------------------------------------------


def ovon_content(world: World, config: Any, num_episodes: int, rng: np.random.Generator, synonyms: bool) -> dict[str, Any]:
    goals = _Goals(world, config)
    valid = goals.valid()
    vocab = world.house.vocabulary
    cats = [c for c in valid if not synonyms or vocab.category(c).synonyms]
    scene = world.house.scene_id
    basename = scene.split("/")[-1]
    episodes, table = [], {}
    for e in range(num_episodes):
        cat = cats[int(rng.integers(len(cats)))]
        name = cat
        if synonyms:
            syns = vocab.category(cat).synonyms
            name = syns[int(rng.integers(len(syns)))]
        objs = valid[cat]
        points = goals.goal_points(objs)
        pos, yaw, geo = _start(goals, rng, points)
        euclid = min(float(np.linalg.norm(p[[0, 2]] - pos[[0, 2]])) for p in points)  # to the nearest view point
        closest = min(objs, key=lambda o: world.navmap.geodesic_distance(pos, goals.goal_points([o])))
        episodes.append({
            "episode_id": f"{world.house.seed:05d}-{e}",
            "scene_id": scene,
            "scene_dataset_config": DATASET_CONFIG,
            "start_position": _r(pos),
            "start_rotation": _xyzw(quat_from_yaw(yaw)),
            "object_category": name,
            "children_object_categories": [],
            "info": {"geodesic_distance": _r(geo), "euclidean_distance": _r(euclid), "closest_goal_object_id": closest.object_id},
        })
        key = f"{basename}_{name}"
        if key not in table:
            table[key] = []
            for o in objs:
                entry = goals.goal_entry(o, with_images=False, category_name=name)
                entry["radius"] = _r(float(np.linalg.norm(o.dims[[0, 2]]) / 2))
                entry["object_name"] = o.object_id
                entry["room_name"] = world.house.rooms[o.room_id].room_type
                table[key].append(entry)
    return {"episodes": episodes, "goals_by_category": dict(sorted(table.items()))}


# --------------------------------------------------------------------------------------------------
# A-EQA
# --------------------------------------------------------------------------------------------------

def _tour_length(world: World, start: np.ndarray, targets: list[np.ndarray]) -> float:
    """Greedy tour visiting every target (nearest first): the path to check a whole-house answer."""
    nav, pos, total = world.navmap, start, 0.0
    remaining = list(targets)
    while remaining:
        dists = [nav.geodesic_distance(pos, [t]) for t in remaining]
        i = int(np.argmin(dists))
        total += dists[i]
        pos = nav.snap(remaining.pop(i))
    return total


def eqa_items(world: World, config: Any, num_episodes: int, rng: np.random.Generator) -> list[dict[str, Any]]:
    """A-EQA items for one house: questions from :mod:`metanav.sim.eqa_questions` (A-EQA's seven
    categories, balanced answers), each with a start far from what shows its answer and the
    reference path length to see it (a tour when several objects or rooms must be looked at)."""
    goals = _Goals(world, config)
    house = world.house
    maker = HouseQuestions(house, lambda o: bool(goals.view_points(o)), AnswerBalancer(house.seed))
    items, seen = [], set()
    for _ in range(num_episodes * 40):
        if len(items) >= num_episodes:
            break
        q = maker.draw(rng)
        if q is None or q.question in seen:
            continue
        seen.add(q.question)
        room_points = [world.navmap.snap(r.center) for r in q.rooms]
        targets = goals.goal_points(q.objects) + room_points
        pos, yaw, _ = _start(goals, rng, targets)
        if len(q.objects) + len(q.rooms) > 1:
            ref = _tour_length(world, pos, [goals.view_points(o)[0].position for o in q.objects] + room_points)
        else:
            ref = world.navmap.geodesic_distance(pos, targets)
        target = q.objects[0] if len(q.objects) == 1 else None
        items.append({
            "question": q.question,
            "answer": q.answer,
            "extra_answers": q.extra,
            "category": q.category,
            "template": q.template,
            "question_id": f"{house.seed:05d}-q{len(items)}",
            "episode_history": house.scene_id,
            "scene_id": house.scene_id,
            "position": _r(pos),
            "rotation": _r(quat_from_yaw(yaw)),
            "object_id": target.object_id if target is not None else None,
            "class": q.klass,
            "reference_path_length": _r(ref),
        })
    return items


# --------------------------------------------------------------------------------------------------
# files and Episodes
# --------------------------------------------------------------------------------------------------


def _rng(house_seed: int, benchmark: str) -> np.random.Generator:
    return np.random.default_rng([house_seed, _CODES[benchmark], 0x45])


def generate_house_data(benchmark: str, house_seed: int, num_episodes: int, config: Any) -> Any:
    """The file content (dict or list, in the real format) of one house's episodes."""
    bench = canonical_benchmark(benchmark)
    if num_episodes <= 0:
        raise ValueError(f"number of episodes must be positive, got {num_episodes}")
    world = world_for_config(house_seed, config)
    rng = _rng(house_seed, bench)
    if bench == "goat":
        return goat_content(world, config, num_episodes, rng)
    if bench in ("ovon", "ovon_synonyms"):
        return ovon_content(world, config, num_episodes, rng, synonyms=bench == "ovon_synonyms")
    return eqa_items(world, config, num_episodes, rng)


def parse_house_data(benchmark: str, data: Any, source: str) -> list[Episode]:
    """Through the parsers of ``metanav.benchmarks`` — the same code path as the real files."""
    bench = canonical_benchmark(benchmark)
    if bench == "goat":
        return parse_goat_content(data, source)
    if bench in ("ovon", "ovon_synonyms"):
        return parse_ovon(data, source)
    return parse_aeqa(data, source)


def generate_benchmark(benchmark: str, num_episodes: int, seed: int, config: Any) -> dict[str, Any]:
    """``{scene basename: file content}`` for ``num_episodes`` episodes over as many houses as needed."""
    if isinstance(num_episodes, bool) or not isinstance(num_episodes, (int, np.integer)) or num_episodes <= 0:
        raise ValueError(f"number of episodes must be a positive integer, got {num_episodes!r}")
    per_house = int(config.sim.episodes_per_house)
    if per_house <= 0:
        raise ValueError(f"sim.episodes_per_house must be positive, got {per_house}")
    n_houses = math.ceil(num_episodes / per_house)
    out: dict[str, Any] = {}
    remaining = int(num_episodes)
    for hs in house_seeds(seed, n_houses):
        n = min(per_house, remaining)
        out[scene_id_for_seed(hs).split("/")[-1]] = generate_house_data(benchmark, hs, n, config)
        remaining -= n
    return out


def make_episodes(benchmark: str, num_episodes: int, seed: int, config: Any) -> list[Episode]:
    """The embedded benchmark the harness runs: deterministic for (benchmark, num_episodes, seed, config).
    The data go through JSON text and BENCH's parsers exactly like a file on disk would."""
    data = generate_benchmark(benchmark, num_episodes, seed, config)
    episodes: list[Episode] = []
    for basename, content in data.items():
        parsed = json.loads(json.dumps(content))
        episodes += parse_house_data(benchmark, parsed, f"embedded:{canonical_benchmark(benchmark)}/{basename}")
    return episodes[:num_episodes]


def write_benchmark(benchmark: str, num_episodes: int, seed: int, config: Any, out_dir: str | Path) -> list[Path]:
    """Write the episodes as the real releases lay them out (gzipped JSON):
    GOAT ``<out>/content/<scene>.json.gz``; OVON the same plus ``<out>/<split>.json.gz`` (no episodes,
    like the real split files); A-EQA one list ``<out>/aeqa_questions.json.gz``."""
    bench = canonical_benchmark(benchmark)
    data = generate_benchmark(bench, num_episodes, seed, config)
    out = Path(out_dir)
    paths: list[Path] = []
    if bench == "eqa":
        items = [item for content in data.values() for item in content]
        paths.append(_write_gz(out / "aeqa_questions.json.gz", items))
        return paths
    for basename, content in data.items():
        paths.append(_write_gz(out / "content" / f"{basename}.json.gz", content))
    if bench != "goat":
        split = "val_seen_synonyms" if bench == "ovon_synonyms" else "val_seen"
        paths.append(_write_gz(out / f"{split}.json.gz", {"episodes": []}))
    return paths


def _write_gz(path: Path, content: Any) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with gzip.open(path, "wt", encoding="utf-8") as fh:
        json.dump(content, fh)
    return path


def read_episode_file(benchmark: str, path: str | Path) -> list[Episode]:
    """Parse one written file (``.json`` or ``.json.gz``); invalid JSON or missing fields raise
    ``ValueError`` (``DatasetFormatError``) naming the file."""
    p = Path(path)
    try:
        if p.name.endswith(".gz"):
            with gzip.open(p, "rt", encoding="utf-8") as fh:
                data = json.load(fh)
        else:
            data = json.loads(p.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError, gzip.BadGzipFile, EOFError) as exc:
        raise ValueError(f"{p}: not a valid (gzipped) JSON episode file: {exc}") from exc
    return parse_house_data(benchmark, data, str(p))

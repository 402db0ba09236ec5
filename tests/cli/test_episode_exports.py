"""A per-episode table beside the JSONL, named episodes (``--episode-ids``),
the house seed of an episode, and export-scene's named GLB nodes and refusal to overwrite."""

from __future__ import annotations

import csv
import hashlib

import evalfakes as F
import trimesh
from cli_runner import run_cli as _run

from metanav.config import load_config
from metanav.envs.embedded import house_seed
from metanav.evaluation.run.harness import run_evaluation

FLAGS = ["eval.progress=false", "eval.pictures=0", "eval.videos=0", "eval.plots=false", "eval.bootstrap_samples=20"]


def _md5(path) -> str:
    return hashlib.md5(path.read_bytes()).hexdigest()


def test_episodes_csv_and_named_episodes(capsys, tmp_path):
    eps = F.make_goat_episodes(3)
    run_evaluation(load_config("fast", "metanav", [*FLAGS, "eval.episodes=3"]), tmp_path / "all", episodes=eps,
                   factory=F.FakeFactory())
    rows = list(csv.DictReader((tmp_path / "all" / "episodes.csv").open()))
    assert [r["episode_key"] for r in rows] == ["fake/room|0", "fake/room|1", "fake/room|2"]
    assert rows[1]["episode_index"] == "1" and rows[1]["success_rate"] == "1.0" and int(rows[1]["subtasks"]) >= 1
    assert rows[0]["house_seed"] == "" and house_seed("embedded/seed-05000003") == 5000003
    cfg = load_config("fast", "metanav", [*FLAGS, "eval.episodes=3", 'eval.episode_ids="fake/room|2,1"'])
    run_evaluation(cfg, tmp_path / "some", episodes=eps, factory=F.FakeFactory())
    rows = list(csv.DictReader((tmp_path / "some" / "episodes.csv").open()))
    assert [(r["episode_id"], r["episode_index"]) for r in rows] == [("1", "1"), ("2", "2")]
    rc, _, err = _run(capsys, "eval", "--episodes", "1", "--episode-ids", "nope,00000-0", "--out", str(tmp_path / "x"))
    assert rc == 2 and "--episode-ids: no episode 'nope' among the first 1" in err and "00000-0'" not in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "x").exists()


def test_export_scene_names_objects_and_keeps_existing_files(capsys, tmp_path):
    path = tmp_path / "house.glb"
    rc, out, err = _run(capsys, "export-scene", "--scene", "embedded/seed-00001", "--out", str(path), "sim.max_rooms=4")
    assert rc == 0, err
    assert "house seed 1" in out
    names = set(trimesh.load(path).graph.nodes_geometry)
    assert "structure" in names and len(names) > 5
    assert all(n == "structure" or n.rsplit("_", 1)[1].isdigit() for n in names)
    before = _md5(path)
    rc, _, err = _run(capsys, "export-scene", "--seed", "2", "--out", str(path), "sim.max_rooms=4")
    assert rc == 2 and "exists; pass --force" in err and len(err.strip().splitlines()) == 1
    assert _md5(path) == before and sorted(p.name for p in tmp_path.iterdir()) == ["house.glb"]
    rc, _, err = _run(capsys, "export-scene", "--scene", "fake/room", "--out", str(tmp_path / "b.glb"))
    assert rc == 2 and "not an embedded scene id: 'fake/room'" in err and not (tmp_path / "b.glb").exists()
    rc, _, err = _run(capsys, "export-scene", "--seed", "2", "--out", str(path), "--force", "sim.max_rooms=4")
    assert rc == 0 and _md5(path) != before

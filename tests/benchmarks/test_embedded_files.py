"""Files the embedded benchmark writes (``metanav.sim.episodes``, real formats) load through the same loaders.

Also the folder conventions those files use: a content folder not named after its split (the split
comes from the split file inside), and an A-EQA folder holding one ``aeqa_questions*.json.gz``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from metanav.benchmarks.aeqa import load_aeqa
from metanav.benchmarks.goat import load_goat
from metanav.benchmarks.ovon import load_ovon

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "benchmarks"


@pytest.mark.parametrize("benchmark", ["goat", "ovon", "eqa"])
def test_written_embedded_episodes_load_like_the_generated_ones(benchmark: str, tmp_path: Path) -> None:
    from metanav.config import load_config
    from metanav.sim import episodes as episodes_mod

    cfg = load_config("fast")
    episodes_mod.write_benchmark(benchmark, 2, 3, cfg, tmp_path)
    made = episodes_mod.make_episodes(benchmark, 2, 3, cfg)
    loaded = {"goat": load_goat, "ovon": load_ovon, "eqa": load_aeqa}[benchmark](tmp_path)
    assert [(e.scene_id, e.episode_id) for e in loaded] == [(e.scene_id, e.episode_id) for e in made]
    assert all(e.scene_id.startswith("embedded/seed-") for e in loaded)
    for a, b in zip(loaded, made):
        np.testing.assert_allclose(a.start.position, b.start.position)
        assert [s.goal_type for s in a.subtasks] == [s.goal_type for s in b.subtasks]
        assert [[g.object_id for g in s.goals] for s in a.subtasks] == [[g.object_id for g in s.goals] for s in b.subtasks]
    if benchmark == "eqa":  # the embedded extension: a finite human-like path length for LLM-SPL
        assert [e.reference_path_length for e in loaded] == [e.reference_path_length for e in made]
        assert all(e.reference_path_length is not None and e.reference_path_length >= 0 for e in loaded)
    if benchmark == "ovon":
        assert {e.info["split"] for e in loaded} <= {"val_seen", "val_seen_synonyms", "val_unseen"}


def test_split_name_from_the_split_file_and_aeqa_folder(tmp_path: Path) -> None:
    run = tmp_path / "my-run"
    (run / "content").mkdir(parents=True)
    src = FIXTURES / "ovon" / "single" / "val_unseen" / "content" / "FixtureScnA.json.gz"
    (run / "content" / src.name).write_bytes(src.read_bytes())
    (run / "val_seen_synonyms.json").write_text(json.dumps({"episodes": []}))
    assert {e.info["split"] for e in load_ovon(run)} == {"val_seen_synonyms"}
    eqa = tmp_path / "eqa"
    eqa.mkdir()
    (eqa / "aeqa_questions.json").write_text((FIXTURES / "aeqa" / "aeqa_questions-3.json").read_text())
    assert [e.episode_id for e in load_aeqa(eqa)] == ["q-0001", "q-0002", "q-0003"]

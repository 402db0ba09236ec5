"""``--data`` that is not benchmark data gets one line saying what it is and what was expected — never
"not found" for a file that exists, never a file taken for a folder, never a flag that does not exist —
and nothing is written, by the run or its dry run."""

from __future__ import annotations

from pathlib import Path

import pytest
from cli_runner import run_cli

EXPECTED = {
    ("goat", "file"): "not a GOAT-Bench content file",
    ("ovon", "file"): "not an HM3D-OVON split file",
    ("eqa", "file"): "not an A-EQA questions file",
    ("goat", "folder"): "no GOAT-Bench content files",
    ("ovon", "folder"): "holds no HM3D-OVON split",
    ("eqa", "folder"): "no A-EQA questions in",
}


@pytest.mark.parametrize("benchmark, kind", sorted(EXPECTED))
@pytest.mark.parametrize("dry", [False, True])
def test_data_that_is_not_benchmark_data_is_named_in_one_line(capsys, tmp_path, benchmark, kind, dry):
    data = tmp_path / "garbage.bin"
    if kind == "file":
        data.write_bytes(b"\x00\x01 not json")
    else:
        data.mkdir()
    out = tmp_path / "out"
    rc, _, err = run_cli(capsys, "eval", "--benchmark", benchmark, "--data", str(data), "--episodes", "1",
                         "--out", str(out), *(["--dry-run"] if dry else []))
    lines = [line for line in err.splitlines() if line.strip()]
    assert rc == 2 and len(lines) == 1, err
    assert EXPECTED[(benchmark, kind)] in lines[0] and str(data) in lines[0]
    assert "not found" not in lines[0] and "split=" not in lines[0]
    if kind == "file":
        assert f"{data}/content" not in lines[0]  # a file is not looked into as a folder
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["garbage.bin"]


def test_several_ovon_splits_point_to_a_split_folder_or_the_split_flag(capsys, tmp_path):
    for split in ("val_seen", "val_unseen"):
        (tmp_path / "ovon" / split / "content").mkdir(parents=True)
        (tmp_path / "ovon" / split / "content" / "scene.json.gz").write_bytes(b"")
    rc, _, err = run_cli(capsys, "eval", "--benchmark", "ovon", "--data", str(tmp_path / "ovon"), "--episodes", "1",
                         "--out", str(tmp_path / "out"), "--dry-run")
    assert rc == 2 and "holds several HM3D-OVON splits (val_seen, val_unseen)" in err
    assert str(Path(tmp_path / "ovon" / "val_seen")) in err and "--split NAME" in err and "split=" not in err
    assert not (tmp_path / "out").exists()

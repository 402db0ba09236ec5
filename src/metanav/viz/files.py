"""Names of an episode's picture files in ``pictures/``, shared by their writers and the run page.

One place decides them so that the page finds exactly what the harness and the recorder wrote:
``<stem>_map.png`` (top-down map), ``<stem>.gif`` (video), ``<stem>_frames/s<i>_<kkk>.jpg`` (what the
agent saw and its map at local step k of subtask i) and ``<stem>_goal<i>.jpg`` (an image goal).
"""

from __future__ import annotations

import re
from pathlib import Path


def stem_for(index: int, scene_id: str, episode_id: str) -> str:
    """A safe file stem for an episode's pictures: ``0003_<scene>_<episode id>``."""
    scene = Path(str(scene_id)).name.split(".")[0]
    raw = f"{int(index):04d}_{scene}_{episode_id}"
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", raw)[:80]


def map_name(stem: str) -> str:
    return f"{stem}_map.png"


def video_name(stem: str) -> str:
    return f"{stem}.gif"


def frames_dir_name(stem: str) -> str:
    return f"{stem}_frames"


def frame_name(subtask_index: int, local_step: int) -> str:
    """Frame of the ``local_step``-th decision (0-based) of subtask ``subtask_index``."""
    return f"s{int(subtask_index)}_{int(local_step):03d}.jpg"


def goal_image_name(stem: str, subtask_index: int) -> str:
    return f"{stem}_goal{int(subtask_index)}.jpg"

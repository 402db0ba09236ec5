"""Jinja2 rendering of the pages, with their CSS and JavaScript inlined (one file, no network)."""

from __future__ import annotations

import base64
import gzip
import json
from functools import lru_cache
from importlib import resources
from typing import Any

import jinja2
from markupsafe import Markup


@lru_cache(maxsize=1)
def _environment() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("metanav.viz.html", "templates"),
        autoescape=jinja2.select_autoescape(["html", "j2"]),
        undefined=jinja2.StrictUndefined,  # a template naming a missing value fails loudly
        trim_blocks=True,
        lstrip_blocks=True,
    )
    env.filters["json_script"] = json_script
    env.filters["packed_json"] = packed_json
    return env


def static_text(name: str) -> str:
    """A file of ``metanav/viz/html/static`` (CSS, JavaScript) as text."""
    return resources.files("metanav.viz.html").joinpath("static", name).read_text(encoding="utf-8")


def json_script(data: Any) -> Markup:
    """``data`` as JSON safe inside ``<script type="application/json">`` (no ``</script>`` break-out)."""
    text = json.dumps(data, separators=(",", ":"), allow_nan=False, ensure_ascii=False)
    text = text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
    return Markup(text)


def packed_json(data: Any) -> Markup:
    """``data`` as gzip-compressed JSON in base64 (about a quarter of the JSON's size); the page's
    script unpacks it with the browser's DecompressionStream."""
    text = json.dumps(data, separators=(",", ":"), allow_nan=False, ensure_ascii=False).encode("utf-8")
    return Markup(base64.b64encode(gzip.compress(text, compresslevel=6, mtime=0)).decode("ascii"))


def render_page(template: str, **context: Any) -> str:
    """Render ``templates/<template>`` with the shared CSS and script inlined."""
    env = _environment()
    return env.get_template(template).render(
        css=Markup(static_text("page.css")), script=Markup(static_text("page.js")), **context
    )

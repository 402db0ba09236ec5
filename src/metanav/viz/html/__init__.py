"""The run page (``report.html``) and the comparison page of ablate / sweep / compare.

Both are single HTML files rendered with Jinja2 from the run's ``summary.json`` and records, with
their CSS and JavaScript inlined (no network, no CDN, no server) and the run's pictures referenced
beside them in ``pictures/``.
"""

from metanav.viz.html.compare_page import write_comparison_page, write_experiment_page
from metanav.viz.html.run_page import PAGE_FILE, write_run_page, write_run_page_from_folder

__all__ = [
    "PAGE_FILE", "write_comparison_page", "write_experiment_page", "write_run_page", "write_run_page_from_folder",
]

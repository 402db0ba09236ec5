"""``metanav view RUN``: open a run folder's ``report.html`` through a local web server.

The page opens straight from disk too (it needs no server); serving it on 127.0.0.1 lets a browser on
another machine reach it through an SSH tunnel. A run folder without ``report.html`` (a run that was
stopped, or written by an older version) gets one built from its ``summary.json`` and
``episodes.jsonl`` first; neither is modified.
"""

from __future__ import annotations

import argparse
import functools
import http.server
import threading
from pathlib import Path

NAME = "view"
HELP = "serve a run folder's report.html on 127.0.0.1 and print its URL (builds the page if it is missing)"
EXAMPLE = "metanav view outputs/eval/goat-metanav --port 8000"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run", metavar="RUN", help="a run folder written by metanav eval / ablate / sweep / compare --out")
    parser.add_argument("--port", type=int, default=8000, metavar="P",
                        help="port on 127.0.0.1 (default 8000; 0 picks a free one)")
    parser.add_argument("--rebuild", action="store_true",
                        help="rebuild report.html from summary.json and episodes.jsonl even if it exists, and draw "
                             "the episode maps a run could not draw (from the inputs it kept in pictures/)")


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: object) -> None:
        pass


def prepare_page(folder: Path, rebuild: bool = False) -> Path:
    """The folder's ``report.html``, built from its records first when missing or asked for."""
    from metanav.evaluation.run import rundir
    from metanav.viz.html import PAGE_FILE, write_run_page_from_folder

    folder = Path(folder)
    if not folder.is_dir():
        raise ValueError(f"{folder} is not a folder; give a run folder written by metanav eval")
    page = folder / PAGE_FILE
    has_run = (folder / rundir.EPISODES_FILE).is_file() or (folder / rundir.SUMMARY_FILE).is_file()
    if has_run and rebuild:
        from metanav.viz.map_inputs import redraw_saved_maps

        for line in redraw_saved_maps(folder):  # maps a run could not draw, from the inputs it kept
            print(f"metanav view: {line}", flush=True)
    if has_run and (rebuild or not page.is_file()):
        write_run_page_from_folder(folder)
    if not page.is_file():
        raise ValueError(f"{folder} has no {PAGE_FILE}, {rundir.EPISODES_FILE} or {rundir.SUMMARY_FILE}: not a metanav run folder")
    return page


def make_server(folder: Path, port: int) -> http.server.ThreadingHTTPServer:
    """A server for ``folder`` bound to 127.0.0.1 only (never an outside interface)."""
    handler = functools.partial(_QuietHandler, directory=str(Path(folder).resolve()))
    return http.server.ThreadingHTTPServer(("127.0.0.1", int(port)), handler)


def run(args: argparse.Namespace) -> int:
    folder = Path(args.run)
    page = prepare_page(folder, rebuild=bool(args.rebuild))
    server = make_server(folder, args.port)
    host, port = server.server_address[:2]
    print(f"serving {folder} at http://{host}:{port}/{page.name}  (Ctrl-C stops; the file also opens from disk: {page.resolve()})",
          flush=True)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        thread.join()
    except KeyboardInterrupt:
        print("stopped")
    finally:
        server.shutdown()
        server.server_close()
    return 0

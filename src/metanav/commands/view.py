"""``metanav view RUN``: open a run folder's ``report.html`` through a local web server.

The page opens straight from disk too (it needs no server); serving it on 127.0.0.1 lets a browser on
another machine reach it through an SSH tunnel. The server's root address redirects to the page, so
``http://127.0.0.1:PORT/`` opens the report rather than a listing of the folder; a port that is taken
is one line naming it (``--port 0`` picks a free one). A run folder without ``report.html`` (a run that was
stopped, or written by an older version) gets one built from its ``summary.json`` and
``episodes.jsonl`` first; neither is modified.
"""

from __future__ import annotations

import argparse
import errno
import functools
import http.server
import threading
from pathlib import Path

NAME = "view"
HELP = "serve a run folder's report.html on 127.0.0.1 and print its URL (builds the page if it is missing)"
EXAMPLE = "metanav view outputs/eval/goat-metanav --port 8000"


def port_number(text: str) -> int:
    """``--port``: a whole number 0–65535 (argparse turns the ``ValueError`` into a usage error)."""
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number (0-65535; 0 picks a free one)") from None
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"{port} is not a port number (0-65535; 0 picks a free one)")
    return port


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run", metavar="RUN", help="a run folder written by metanav eval / ablate / sweep / compare --out")
    parser.add_argument("--port", type=port_number, default=8000, metavar="P",
                        help="port on 127.0.0.1 (default 8000; 0 picks a free one)")
    parser.add_argument("--rebuild", action="store_true",
                        help="rebuild report.html from summary.json and episodes.jsonl even if it exists, and draw "
                             "the episode maps a run could not draw (from the inputs it kept in pictures/)")


class _PageHandler(http.server.SimpleHTTPRequestHandler):
    """Serves the folder, quietly; its root ``/`` redirects to the page (``page``), so the address
    without a file name opens the report, not a listing of the folder."""

    page = "report.html"

    def log_message(self, format: str, *args: object) -> None:
        pass

    def _redirect_root(self) -> bool:
        if self.path.split("?", 1)[0].split("#", 1)[0] not in ("", "/"):
            return False
        self.send_response(302)
        self.send_header("Location", "/" + self.page)
        self.send_header("Content-Length", "0")
        self.end_headers()
        return True

    def do_GET(self) -> None:
        if not self._redirect_root():
            super().do_GET()

    def do_HEAD(self) -> None:
        if not self._redirect_root():
            super().do_HEAD()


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


def make_server(folder: Path, port: int, page: str = "report.html") -> http.server.ThreadingHTTPServer:
    """A server for ``folder`` bound to 127.0.0.1 only (never an outside interface); ``/`` redirects
    to ``page``. A port that is taken (or not ours to bind) is a ``ValueError`` in one line, naming
    it and what to do."""
    handler_class = type("PageHandler", (_PageHandler,), {"page": page})
    handler = functools.partial(handler_class, directory=str(Path(folder).resolve()))
    try:
        return http.server.ThreadingHTTPServer(("127.0.0.1", int(port)), handler)
    except OSError as exc:
        if exc.errno == errno.EADDRINUSE:
            raise ValueError(f"port {port} on 127.0.0.1 is already in use (another metanav view?); "
                             "pass --port 0 to pick a free one, or another --port") from None
        if exc.errno in (errno.EACCES, errno.EPERM):
            raise ValueError(f"port {port} on 127.0.0.1 may not be used by this user (ports below 1024 need "
                             "privileges); pass --port 0 to pick a free one, or a --port above 1023") from None
        raise


def run(args: argparse.Namespace) -> int:
    folder = Path(args.run)
    page = prepare_page(folder, rebuild=bool(args.rebuild))
    server = make_server(folder, args.port, page.name)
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

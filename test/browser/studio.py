"""Foxglove Studio 1.48 in headless Chromium: a static server for the app and a playwright driver.

The app is ``@foxglove/studio-base``'s prebuilt bundle (``node_modules``, installed by
``make setup-browser`` from ``package-lock.json``), loaded by ``app/index.html`` with React 17.
``StudioServer`` serves it on 127.0.0.1 (and ``/layout.json``, the layout the host page seeds);
``launch_chromium`` starts Debian's ``/usr/bin/chromium`` through playwright with the flags that
work here (no sandbox, no GPU, SwiftShader, no background network); ``StudioPage`` opens the app
and reads what a person would see.

Example::

    with StudioServer(LAYOUT) as app, sync_playwright() as pw:
        context = launch_chromium(pw, tmp_path / 'profile')
        page = StudioPage(context.new_page(), app.url)
        page.open(f'ds=foxglove-websocket&ds.url=ws://127.0.0.1:{port}')
        page.wait_for_text('ws://127.0.0.1:{port}')
"""

from __future__ import annotations

from functools import partial
import http.server
import importlib.util
import os
from pathlib import Path
import shutil
import threading
import time
from typing import Callable

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
APP_DIR = HERE / 'app'
NODE_MODULES = HERE / 'node_modules'
STUDIO_ASSETS = NODE_MODULES / '@foxglove' / 'studio-base' / 'assets'
REACT_UMD = NODE_MODULES / 'react' / 'umd' / 'react.production.min.js'
REACT_DOM_UMD = NODE_MODULES / 'react-dom' / 'umd' / 'react-dom.production.min.js'
DEFAULT_LAYOUT = REPO / 'config' / 'foxglove_layout.json'

#: Chromium flags: no sandbox (root), software GL without ANGLE stalls, and nothing that dials
#: out (the network here refuses every connection but the registries).
CHROMIUM_ARGS = [
    '--no-sandbox', '--disable-gpu', '--enable-unsafe-swiftshader',
    '--disable-background-networking', '--disable-component-update', '--disable-sync',
    '--no-first-run', '--disable-quic', '--disable-dev-shm-usage',
]


def chromium_path() -> str | None:
    """Return the Chromium executable (``KIN_ROS_CHROMIUM`` or Debian's), or None."""
    for candidate in (os.environ.get('KIN_ROS_CHROMIUM'), '/usr/bin/chromium',
                      shutil.which('chromium'), shutil.which('chromium-browser')):
        if candidate and Path(candidate).is_file() and os.access(candidate, os.X_OK):
            return candidate
    return None


def missing() -> str | None:
    """Say what the browser test lacks (None: chromium, playwright and the app are there)."""
    gaps = []
    if chromium_path() is None:
        gaps.append('chromium (apt-get install chromium)')
    if importlib.util.find_spec('playwright') is None:
        gaps.append('the playwright Python package (requirements.txt)')
    for path, what in ((STUDIO_ASSETS / 'index.js', '@foxglove/studio-base'),
                       (REACT_UMD, 'react'), (REACT_DOM_UMD, 'react-dom')):
        if not path.is_file():
            gaps.append(f'{what} in {NODE_MODULES.relative_to(REPO)}')
    if not gaps:
        return None
    return 'browser test needs ' + ', '.join(gaps) + ': run `make setup-browser`'


class _Handler(http.server.SimpleHTTPRequestHandler):
    """Serve ``/`` from app/, ``/assets`` from studio-base, ``/vendor`` React, ``/layout.json``."""

    extensions_map = {**http.server.SimpleHTTPRequestHandler.extensions_map,
                      '.js': 'text/javascript', '.wasm': 'application/wasm',
                      '.json': 'application/json', '.mcap': 'application/octet-stream'}

    def __init__(self, *args, layout: Path, files: dict[str, Path], not_found: list[str],
                 **kwargs):
        self._layout = layout
        self._files = files
        self._not_found = not_found
        super().__init__(*args, directory=str(APP_DIR), **kwargs)

    def send_error(self, code: int, message: str | None = None, explain: str | None = None):
        if code == 404:
            self._not_found.append(self.path)
        super().send_error(code, message, explain)

    def translate_path(self, path: str) -> str:
        route = path.split('?', 1)[0].split('#', 1)[0]
        if route == '/layout.json':
            return str(self._layout)
        if route.startswith('/files/') and route[len('/files/'):] in self._files:
            return str(self._files[route[len('/files/'):]])
        if route == '/vendor/react.production.min.js':
            return str(REACT_UMD)
        if route == '/vendor/react-dom.production.min.js':
            return str(REACT_DOM_UMD)
        if route.startswith('/assets/'):
            relative = Path(route[len('/assets/'):])
            if '..' not in relative.parts:
                return str(STUDIO_ASSETS / relative)
        return super().translate_path(path)

    def end_headers(self) -> None:
        self.send_header('Cache-Control', 'no-store')
        super().end_headers()

    def log_message(self, format: str, *args) -> None:  # noqa: A002 - the base class's name
        pass


class StudioServer:
    """Serve the Studio app on ``http://127.0.0.1:<port>/`` in a thread (port 0: a free one).

    ``layout`` is the JSON the host page seeds as the selected layout; ``files`` maps names to
    files served under ``/files/<name>``.
    """

    def __init__(self, layout: Path = DEFAULT_LAYOUT, port: int = 0,
                 files: dict[str, Path] | None = None):
        """Bind at once; serve from ``start()`` (or ``with``)."""
        #: Paths the app asked for that do not exist (404), in order.
        self.not_found: list[str] = []
        handler = partial(_Handler, layout=Path(layout), files=dict(files or {}),
                          not_found=self.not_found)
        self._httpd = http.server.ThreadingHTTPServer(('127.0.0.1', port), handler)
        self._httpd.daemon_threads = True
        self.port = self._httpd.server_address[1]
        self._thread = threading.Thread(target=self._httpd.serve_forever, daemon=True,
                                        name='studio-http')

    @property
    def url(self) -> str:
        """The app's address (``index.html`` at the root)."""
        return f'http://127.0.0.1:{self.port}/'

    def start(self) -> StudioServer:
        """Start serving in a thread; return self."""
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop serving and close the socket."""
        if self._thread.is_alive():
            self._httpd.shutdown()
            self._thread.join(timeout=5.0)
        self._httpd.server_close()

    def __enter__(self) -> StudioServer:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


def launch_chromium(playwright, profile_dir: Path, width: int = 1600, height: int = 900):
    """Launch headless Chromium with a fresh profile in ``profile_dir``; return the context."""
    executable = chromium_path()
    if executable is None:
        raise FileNotFoundError(missing())
    profile_dir.mkdir(parents=True, exist_ok=True)
    return playwright.chromium.launch_persistent_context(
        str(profile_dir), executable_path=executable, headless=True, args=CHROMIUM_ARGS,
        viewport={'width': width, 'height': height}, timeout=60_000)


class StudioPage:
    """One page of the app: open it with query parameters, collect the console, read the DOM."""

    def __init__(self, page, app_url: str):
        """Wrap a playwright ``Page``; every console message is kept in ``console``."""
        self.page = page
        self.app_url = app_url
        self.console: list[str] = []
        page.on('console', lambda message: self.console.append(
            f'{message.type}: {message.text}'))
        page.on('pageerror', lambda error: self.console.append(f'pageerror: {error}'))

    def open(self, query: str = '') -> None:
        """Load ``index.html?<query>`` and wait until Studio has rendered its workspace."""
        self.page.goto(self.app_url + 'index.html' + (f'?{query}' if query else ''),
                       wait_until='load', timeout=120_000)
        self.page.wait_for_selector('[data-testid="panel-mosaic-container"], .mosaic',
                                    timeout=120_000)

    def text(self) -> str:
        """Return the page's visible text (``innerText``; no-break spaces as spaces)."""
        return self.page.evaluate('document.body.innerText').replace('\xa0', ' ')

    def shows(self, needle: str) -> bool:
        """Whether ``needle`` is on the page, also where Studio breaks a long name in lines."""
        return needle in self.text() or needle in self.page.evaluate(
            'document.body.textContent').replace('\xa0', ' ')

    def wait_for(self, predicate: Callable[[], object], what: str,
                 timeout: float = 60.0, period: float = 0.25):
        """Poll ``predicate`` until truthy; raise AssertionError naming ``what`` and the page."""
        deadline = time.monotonic() + timeout
        while True:
            value = predicate()
            if value:
                return value
            if time.monotonic() > deadline:
                raise AssertionError(f'{what} not seen within {timeout} s; page text:\n'
                                     f'{self.text()[:3000]}\nconsole:\n'
                                     + '\n'.join(self.console[-40:]))
            self.page.wait_for_timeout(period * 1000)

    def wait_for_text(self, needle: str, timeout: float = 60.0) -> str:
        """Wait until the page ``shows(needle)``; return its visible text then."""
        self.wait_for(lambda: self.shows(needle), repr(needle), timeout)
        return self.text()

    def problems(self) -> list[str]:
        """Console lines that report a player problem or an uncaught error."""
        return [line for line in self.console
                if 'player problem' in line.lower() or line.startswith('pageerror')]

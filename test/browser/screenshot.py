"""Take the README's screenshot: Foxglove Studio with the project layout on a running bridge.

Run beside ``foxglove_bridge`` (same ROS_DOMAIN_ID); ``--run`` starts the scene once the app is
connected (and stops it with SIGINT after the shot), so the picture is taken ``--settle``
seconds into it, with both robots still in view::

    .venv/bin/python test/browser/screenshot.py --port 8765 --output docs/img/foxglove_live.png \
        --run '.venv/bin/bringup config/demo.yaml' --settle 8

It opens the app in headless Chromium (``make setup-browser``), waits until both robots'
odometry, ``/tf`` and ``/tf_static`` have arrived (start it before the robots to catch them
near the start), lets the trails grow for ``--settle`` seconds and saves a 1600x900 PNG.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import re
import shlex
import subprocess
import sys
import tempfile
import time

from studio import StudioPage, StudioServer, launch_chromium, missing

from kin_ros.process_group import stop_process_group


def main(argv: list[str] | None = None) -> int:
    """Save the screenshot; return 1 (with the reason) when the browser or the app is missing."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--port', type=int, default=8765, help='foxglove_bridge port')
    parser.add_argument('--output', type=Path, default=Path('docs/img/foxglove_live.png'))
    parser.add_argument('--settle', type=float, default=8.0,
                        help='seconds after the start of --run (or the data) to take the shot')
    parser.add_argument('--run', default='', help='command starting the scene once connected')
    args = parser.parse_args(argv)
    reason = missing()
    if reason:
        print(f'screenshot: {reason}', file=sys.stderr)
        return 1
    from playwright.sync_api import sync_playwright

    with StudioServer() as app, sync_playwright() as playwright, \
            tempfile.TemporaryDirectory() as profile:
        context = launch_chromium(playwright, Path(profile))
        page = StudioPage(context.new_page(), app.url)
        page.open(f'ds=foxglove-websocket&ds.url=ws://127.0.0.1:{args.port}')
        page.wait_for_text('kin_ros foxglove_bridge')
        page.wait_for_text('Topics')
        scene = None
        started = time.monotonic()
        if args.run:
            scene = subprocess.Popen(shlex.split(args.run), start_new_session=True,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            # Both robots' odometry and the static transforms have arrived.
            for topic in ('/robot1/odom', '/car1/odom', '/tf', '/tf_static'):
                page.wait_for(lambda t=topic: re.search(
                    rf'\n{t}\n[^\n]+\n[1-9][\d,]*\n', page.text()), f'messages on {topic}',
                    timeout=120.0)
            if not args.run:
                started = time.monotonic()
            page.page.wait_for_timeout(max(0.0, started + args.settle - time.monotonic()) * 1000)
            args.output.parent.mkdir(parents=True, exist_ok=True)
            page.page.screenshot(path=str(args.output))
            print(f'screenshot: {time.monotonic() - started:.1f} s after the start')
        finally:
            if scene is not None:
                stop_process_group(scene)
        context.close()
    print(f'screenshot: wrote {args.output}')
    return 0


if __name__ == '__main__':
    sys.exit(main())

#!/usr/bin/env bash
# Install what the browser test (test/ros/test_live_app.py) needs; `make setup-browser` runs it.
#   - Chromium: Debian's package (playwright cannot download its own browser builds here);
#   - Foxglove Studio 1.48's prebuilt web app and React 17, from npm (package-lock.json);
#   - the playwright Python package comes with requirements.txt (make setup).
# Never fails the build: what cannot be installed is reported, and the test then skips saying
# what is missing.
set -u
cd "$(dirname "$0")"
status=0

chromium=$(command -v chromium || command -v chromium-browser || true)
if [ -z "$chromium" ]; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        echo 'setup-browser: installing chromium (apt-get)'
        { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium; } \
            >/tmp/kin_ros-apt-chromium.log 2>&1 \
            || { echo 'setup-browser: apt-get install chromium failed (see /tmp/kin_ros-apt-chromium.log)' >&2; status=1; }
    else
        echo 'setup-browser: chromium is missing: install it (e.g. sudo apt-get install chromium)' >&2
        status=1
    fi
fi

if ! command -v npm >/dev/null; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        echo 'setup-browser: installing npm (apt-get)'
        { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq npm; } \
            >/tmp/kin_ros-apt-npm.log 2>&1 || true
    fi
fi
if command -v npm >/dev/null; then
    if [ ! -f node_modules/.package-lock.json ] || [ package-lock.json -nt node_modules/.package-lock.json ]; then
        echo 'setup-browser: npm ci (@foxglove/studio-base 1.48.0, react 17.0.2, react-dom 17.0.2)'
        npm ci --no-audit --no-fund --ignore-scripts --loglevel=error \
            || { echo 'setup-browser: npm ci failed' >&2; status=1; }
    fi
else
    echo 'setup-browser: npm is missing: install Node.js and npm' >&2
    status=1
fi

if [ $status != 0 ]; then
    echo 'setup-browser: incomplete; the browser test will skip and say why' >&2
fi
exit 0

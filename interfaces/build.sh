#!/usr/bin/env bash
# Build and install interfaces/tf2_msgs into a venv that has the ros-jazzy-* wheels of
# requirements.txt, unless that venv can already import tf2_msgs.msg (a full ROS 2 install).
#
#   bash interfaces/build.sh VENV
#
# Needs cmake >= 3.21, a C and C++ compiler and the interpreter's Python headers; ninja is used
# when present, make otherwise (CMAKE_GENERATOR overrides). About 20-60 s on 2 cores. Logs go to
# VENV/build/.
set -euo pipefail

die() { echo "make setup: $*" >&2; exit 1; }

[[ $# -eq 1 ]] || die 'usage: bash interfaces/build.sh VENV'
VENV=$(cd "$1" && pwd)
PY=$VENV/bin/python
SRC=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/tf2_msgs
BUILD=$VENV/build/tf2_msgs
LOG=$VENV/build/tf2_msgs.log
export AMENT_PREFIX_PATH=$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}

if "$PY" -c 'import tf2_msgs.msg' >/dev/null 2>&1; then
  exit 0
fi

# What the build needs, each missing piece as one line that says what to install.
command -v cmake >/dev/null 2>&1 \
  || die 'building tf2_msgs needs cmake >= 3.21: install it (apt-get install cmake, or pip install cmake)'
cmake_version=$(cmake --version | sed -n 's/^cmake version \([0-9][0-9.]*\).*/\1/p')
[[ "$(printf '%s\n3.21\n' "$cmake_version" | sort -V | head -1)" == 3.21 ]] \
  || die "building tf2_msgs needs cmake >= 3.21, found $cmake_version: install a newer one (pip install cmake)"
have_one() { local t; for t in "$@"; do command -v "$t" >/dev/null 2>&1 && return 0; done; return 1; }
have_one ${CC:-cc gcc clang} && have_one ${CXX:-c++ g++ clang++} \
  || die 'building tf2_msgs needs a C and C++ compiler: install one (apt-get install g++)'
"$PY" -c 'import os, sysconfig; assert os.path.isfile(os.path.join(sysconfig.get_paths()["include"], "Python.h"))' \
  2>/dev/null || die 'building tf2_msgs needs the Python 3.12 headers (Python.h): install them (apt-get install python3.12-dev)'
"$PY" -c 'import rosidl_pycommon, catkin_pkg' 2>/dev/null \
  || die 'building tf2_msgs needs the build wheels of requirements.txt: run pip install -r requirements.txt in the venv'
if [[ -n "${CMAKE_GENERATOR:-}" ]]; then GENERATOR=$CMAKE_GENERATOR
elif command -v ninja >/dev/null 2>&1; then GENERATOR=Ninja
else GENERATOR='Unix Makefiles'; fi

echo "make setup: building tf2_msgs (no tf2_msgs in this ROS 2) into $VENV, log in $LOG"
mkdir -p "$VENV/build"
: > "$LOG"
step() {
  "$@" >> "$LOG" 2>&1 || { tail -30 "$LOG" >&2; die "building tf2_msgs failed at: $*"; }
}
# The virtual environment's bin first: the rosidl generators run as its Python scripts.
export PATH=$VENV/bin:$PATH
step cmake -S "$SRC" -B "$BUILD" -G "$GENERATOR" \
  -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$VENV" \
  -DCMAKE_INSTALL_PREFIX="$VENV" \
  -DPython3_EXECUTABLE="$PY" \
  -DBUILD_TESTING=OFF
step cmake --build "$BUILD" --parallel "${JOBS:-2}"
step cmake --install "$BUILD"
"$PY" -c 'import tf2_msgs.msg, tf2_msgs.srv, tf2_msgs.action' >> "$LOG" 2>&1 \
  || { tail -30 "$LOG" >&2; die "tf2_msgs was built but does not import; see $LOG"; }
echo "make setup: tf2_msgs installed into $VENV"

#!/usr/bin/env bash
# One entry point for a fresh Debian 12 machine (as root) or a developer's:
#   ./run.sh demo    install what is missing, build, dock the simulated robot
#   ./run.sh test    install what is missing, build, run every test (pytest)
#   ./run.sh bench   install, build, run the benchmarks under bench/
#   ./run.sh build   install and build only
#   ./run.sh install install, build and install into the workspace's install space ($ws/install)
#   ./run.sh shell CMD...   run CMD in the built environment
set -euo pipefail
# ROS lives on Debian's /usr/bin/python3; a pyenv python3 first on PATH breaks
# rostest's helpers silently (they start with '#!/usr/bin/env python3').
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:$PATH"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# The workspace lives outside the package: rosrun and roslaunch search the
# package folder for executables and would find the devel-space copies too.
ws="${LASER_NODE_WS:-$HOME/.cache/laser_node/ws-$(printf %s "$here" | md5sum | cut -c1-8)}"

install_deps() {
  local missing=()
  while read -r pkg; do
    [[ -z "$pkg" || "$pkg" == \#* ]] && continue
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "ok installed" || missing+=("$pkg")
  done < "$here/deps/apt.txt"
  if ((${#missing[@]})); then
    echo "run.sh: installing ${#missing[@]} Debian packages: ${missing[*]}"
    local sudo=""; [[ $(id -u) -ne 0 ]] && sudo="sudo"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  fi
}

build() {  # extra arguments: catkin_make targets (install)
  mkdir -p "$ws/src"
  [[ -e "$ws/src/laser_node" ]] || ln -s "$here" "$ws/src/laser_node"
  # catkin_make only reconfigures and recompiles what changed. Where ccache is installed, a fresh
  # clone (CI's) reuses the binding's objects compiled for another: paths are hashed relative to the
  # build folder, which has the same shape in every workspace.
  if [[ -z "${CMAKE_CXX_COMPILER_LAUNCHER:-}" ]] && command -v ccache >/dev/null; then
    export CMAKE_CXX_COMPILER_LAUNCHER=ccache CCACHE_BASEDIR=/
  fi
  (cd "$ws" && catkin_make -DPYTHON_EXECUTABLE=/usr/bin/python3 -DCMAKE_BUILD_TYPE=Release "$@" >"$ws/build.log" 2>&1) \
    || { tail -n 60 "$ws/build.log"; echo "run.sh: build failed, full log in $ws/build.log"; exit 1; }
}

in_env() {
  local cmd=("$@")
  # `source` inside a function hands the script the function's arguments: setup.bash would
  # see the caller's ("CMD --help") as its own. It must see none.
  set --
  set +u
  # shellcheck disable=SC1091
  source "$ws/devel/setup.bash"
  set -u
  export ROS_HOME="${ROS_HOME:-$ws/ros_home}"
  # the workspace, for the tests that install it (test_packaging.py)
  export LASER_NODE_WS="$ws"
  "${cmd[@]}"
}

cmd="${1:-test}"; shift || true
case "$cmd" in
  build) install_deps; build ;;
  install) install_deps; build install ;;
  test)  install_deps; build
         # Two workers (LASER_NODE_TEST_WORKERS=0: one process): the ROS suites in order on one, the rest beside.
         in_env /usr/bin/python3 -m pytest -p no:cacheprovider -ra --durations=25 \
           -n "${LASER_NODE_TEST_WORKERS:-2}" --dist loadgroup "$here/test" "$@" ;;
  demo)  install_deps; build
         # A master of its own (started by experiments), apart from any the user runs.
         export ROS_MASTER_URI="${LASER_NODE_DEMO_MASTER:-http://localhost:11411}"
         in_env rosrun laser_node experiments --demo --out "$PWD/laser_node_demo" "$@" ;;
  bench) install_deps; build; in_env bash "$here/bench/run_all.sh" "$@" ;;
  shell) in_env "$@" ;;
  *) echo "usage: ./run.sh {demo|test|bench|build|install|shell CMD...}" >&2; exit 2 ;;
esac

# Shared by scripts/test and scripts/demo: install what is missing, build the catkin workspace.
# Sourced, not run. Everything ROS uses Debian's /usr/bin/python3 (pyenv's has no ROS modules).
set -euo pipefail

REPO_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
WS="$REPO_ROOT/.catkin_ws"
export PATH="/usr/bin:$PATH"

DEBIAN_PACKAGES=(
  build-essential cmake pkg-config
  catkin ros-core-dev ros-base-dev python3-rostest python3-roslaunch python3-rosbag rosbash
  libeigen3-dev libboost-dev libfftw3-dev libyaml-cpp-dev zlib1g-dev nlohmann-json3-dev libcli11-dev libpcg-cpp-dev
  googletest libgtest-dev libbenchmark-dev python3-matplotlib python3-yaml python3-pyqt5 clang-format
  libdiagnostic-updater-dev python3-diagnostic-msgs python3-visualization-msgs python3-std-srvs
  libsensor-msgs-dev python3-sensor-msgs libtf2-msgs-dev python3-tf2-msgs
  libdynamic-reconfigure-config-init-mutex-dev python3-dynamic-reconfigure
  slurm-wlm munge
)

# With arguments: those packages instead of the project's own (e.g. rviz for a screenshot).
ensure_packages() {
  local missing=() wanted=("$@")
  [ ${#wanted[@]} -gt 0 ] || wanted=("${DEBIAN_PACKAGES[@]}")
  for p in "${wanted[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    echo "== installing: ${missing[*]}"
    if [ "$(id -u)" -ne 0 ]; then echo "need root to apt-get install ${missing[*]}" >&2; exit 1; fi
    apt-get update
    DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "${missing[@]}"
  fi
}

# The package in the workspace is a directory of links to the repository's top-level entries,
# not one link to the repository: that would contain the workspace itself, and every `rosrun`
# (a `find -L` over the package) printed two "File system loop detected" lines and walked the
# build tree.
link_package_sources() {
  local pkg="$WS/src/granular_langevin" entry
  if [ -L "$pkg" ]; then rm "$pkg"; fi
  mkdir -p "$pkg"
  find "$pkg" -maxdepth 1 -type l ! -exec test -e {} \; -delete  # entries since removed
  for entry in "$REPO_ROOT"/*; do ln -sfn "$entry" "$pkg/$(basename "$entry")"; done
}

build_workspace() {
  mkdir -p "$WS/src"
  link_package_sources
  (cd "$WS" && catkin_make -DCMAKE_BUILD_TYPE=Release -DPYTHON_EXECUTABLE=/usr/bin/python3 \
      -j"$(nproc)" "$@")
}

source_workspace() {
  set +u
  # shellcheck disable=SC1091
  source "$WS/devel/setup.bash"
  set -u
}

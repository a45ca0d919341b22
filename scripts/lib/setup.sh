# Shared by scripts/demo and scripts/test: installs missing Debian packages, then configures and builds.
# Source it; it defines functions only.

scanmesh_root() { cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd; }

# Installs every package of scripts/debian-packages.txt that is not installed yet (needs root).
scanmesh_install_packages() {
  local root list missing=()
  root=$(scanmesh_root)
  mapfile -t list < <(grep -v '^\s*#' "$root/scripts/debian-packages.txt" | awk 'NF {print $1}')
  for p in "${list[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -eq 0 ]; then
    echo "== packages: all ${#list[@]} installed"
    return 0
  fi
  echo "== packages: installing ${missing[*]}"
  local sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
}

# scanmesh_build PRESET [TARGET...]: configures (once) and builds a CMake preset.
scanmesh_build() {
  local root preset=$1
  shift
  root=$(scanmesh_root)
  (cd "$root" && cmake --preset "$preset" >/dev/null && cmake --build --preset "$preset" -- "$@")
}

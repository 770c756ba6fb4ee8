#!/usr/bin/env bash
# Installs every Debian package the project needs to build, test and run.
# Idempotent: asks dpkg what is already there and installs only what is missing.
# Uses sudo when not root. Also installs the npm test helpers of tests/interop.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"

packages=(
  # toolchain
  build-essential cmake ninja-build pkg-config git
  # data plane
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools
  # model library
  libeigen3-dev libsuitesparse-dev libboost-math-dev
  # report figures (PNG and SVG)
  libcairo2-dev
  # file formats and command line
  libyaml-cpp-dev libcli11-dev libspdlog-dev libfmt-dev nlohmann-json3-dev
  libmatio-dev libzstd-dev liblz4-dev zlib1g-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
  # interoperability tests (a third-party MCAP/CDR reader in node)
  nodejs npm
  # system tests (network namespaces) and measuring
  iproute2 time jq lz4
  # the x86-64 baseline clone of the vector kernels, tested on an emulated processor
  qemu-user
)

sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then sudo_cmd=(sudo); fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    # a tool that is already on PATH from elsewhere (e.g. node) counts as present
    case "$p" in
      nodejs) command -v node >/dev/null 2>&1 && continue ;;
      npm) command -v npm >/dev/null 2>&1 && continue ;;
    esac
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} Debian packages already installed"
else
  echo "setup: installing ${#missing[@]} missing Debian packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  # apt lists may be absent on a fresh machine; refresh them once
  if [ ! -d /var/lib/apt/lists ] || [ -z "$(ls -A /var/lib/apt/lists 2>/dev/null | grep -v lock)" ] \
     || ! apt-cache show "${missing[0]}" >/dev/null 2>&1; then
    echo "setup: apt-get update"
    "${sudo_cmd[@]}" apt-get update -q
  fi
  "${sudo_cmd[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# npm helpers for the interoperability test, pinned by package-lock.json
if [ -f "$root/tests/interop/package.json" ]; then
  if [ ! -d "$root/tests/interop/node_modules" ] || \
     [ "$root/tests/interop/package-lock.json" -nt "$root/tests/interop/node_modules" ]; then
    echo "setup: npm ci in tests/interop"
    (cd "$root/tests/interop" && npm ci --no-audit --no-fund --loglevel=error)
    touch "$root/tests/interop/node_modules"
  else
    echo "setup: npm helpers of tests/interop already installed"
  fi
fi

#!/usr/bin/env bash
# Installs every Debian package that medmesh's build, tests, benchmarks and tools need.
# Used by the README quick start, .ci/run and docker/Dockerfile. Run as root on Debian 12.
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive
PACKAGES=(
  build-essential cmake ninja-build pkg-config git ca-certificates jq bc python3-jsonschema
  libeigen3-dev libopenmesh-dev libdraco-dev draco
  libnifti2-dev libteem-dev zlib1g-dev libssl-dev
  libcgal-dev libnanoflann-dev libtbb-dev
  libspdlog-dev libfmt-dev libcli11-dev nlohmann-json3-dev liblbfgspp-dev
  libcpp-httplib-dev libyaml-dev wrk libhiredis-dev redis-server
  libgtest-dev libgmock-dev libbenchmark-dev
  clang libclang-rt-14-dev clang-format clang-tidy
  libdcmtk-dev dcmtk python3-pydicom python3-numpy
  chromium orthanc orthanc-python
)
# The viewer's browser test and the OpenAPI lint run node packages (web/, proto/ lock files).
command -v npm >/dev/null || PACKAGES+=(nodejs npm)
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  SUDO=""
  [[ $(id -u) -ne 0 ]] && SUDO="sudo"
  $SUDO apt-get update -qq
  # Orthanc's package starts a system service on install; the PACS test starts its own on loopback,
  # so service starts are refused during the install (the usual container policy-rc.d guard).
  guard=""
  if [[ ! -e /usr/sbin/policy-rc.d ]]; then
    guard=/usr/sbin/policy-rc.d
    printf '#!/bin/sh\nexit 101\n' | $SUDO tee "$guard" >/dev/null
    $SUDO chmod +x "$guard"
  fi
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
  if [[ -n $guard ]]; then $SUDO rm -f "$guard"; fi
fi
echo "install-deps: all ${#PACKAGES[@]} packages present"

# npm packages from the committed lock files, into git-ignored node_modules: three.js and
# playwright-core for the web viewer and its browser test, @redocly/cli for the OpenAPI lint.
cd "$(dirname "$0")/.."
for dir in web proto; do
  [[ -f $dir/package-lock.json ]] || continue  # e.g. the Docker build stage, before the sources are copied
  if [[ ! -f $dir/node_modules/.package-lock.json || $dir/package-lock.json -nt $dir/node_modules/.package-lock.json ]]; then
    npm ci --prefix "$dir" --no-audit --no-fund --loglevel=error
  fi
done
echo "install-deps: npm packages of web/ and proto/ present"

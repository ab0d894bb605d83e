#!/usr/bin/env bash
# Quick start, command 1: installs the Debian packages, builds, and starts medmeshd in the foreground
# with the shipped default model (models/default.mmodel.json) on ${MEDMESHD_HOST:-127.0.0.1}:${MEDMESHD_PORT:-8080}.
# Extra args go to medmeshd (see `build/server/medmeshd --help`); Ctrl-C drains and exits.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
BUILD_DIR=${BUILD_DIR:-build} bash scripts/build.sh
exec "${BUILD_DIR:-build}/server/medmeshd" --models models "$@"

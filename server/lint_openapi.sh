#!/usr/bin/env bash
# ctest proto_openapi_lint: Redocly lint of proto/openapi.yaml (OpenAPI 3.1). Uses proto/node_modules
# (npm ci --prefix proto); skips (exit 77) with a message when node/npm or the package are absent.
set -euo pipefail
proto="$(cd "$(dirname "$0")/../proto" && pwd)"
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  echo "SKIP: node/npm not installed; the OpenAPI lint needs them (npm ci --prefix proto)"
  exit 77
fi
if [[ ! -x "$proto/node_modules/.bin/redocly" ]]; then
  if ! (cd "$proto" && timeout 120 npm ci --no-audit --no-fund >/dev/null 2>&1); then
    echo "SKIP: @redocly/cli is not installed and npm ci failed (no registry?); run npm ci --prefix proto"
    exit 77
  fi
fi
cd "$proto" && npm run --silent lint

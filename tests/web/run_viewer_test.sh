#!/bin/sh
# ctest wrapper for viewer_test.mjs: skips (77) with a message when the browser, node or the npm
# packages (npm ci --prefix web) are missing. Usage: run_viewer_test.sh MEDMESHD SOURCE_DIR OUT_DIR
chromium="${MEDMESH_CHROMIUM:-/usr/bin/chromium}"
if ! command -v node >/dev/null 2>&1; then echo "SKIP: node is not installed"; exit 77; fi
if [ ! -x "$chromium" ]; then echo "SKIP: no chromium at $chromium (apt-get install chromium)"; exit 77; fi
if [ ! -f "$2/web/node_modules/playwright-core/package.json" ] || [ ! -f "$2/web/node_modules/three/build/three.module.js" ]; then
  echo "SKIP: web/node_modules is incomplete; run: npm ci --prefix $2/web"; exit 77
fi
MEDMESH_CHROMIUM="$chromium" exec node "$2/tests/web/viewer_test.mjs" "$@"

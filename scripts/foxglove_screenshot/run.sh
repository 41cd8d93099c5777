#!/usr/bin/env bash
# Picture a bag, or a live graph, in Foxglove Studio 1.48 with the repository's layout (docs/foxglove.md):
#   scripts/foxglove_screenshot/run.sh BAG_DIR OUT.png [SECONDS_INTO_THE_BAG] [WAIT_S]
#   scripts/foxglove_screenshot/run.sh ws://127.0.0.1:PORT OUT.png [WAIT_S]   (a running foxglove_bridge)
# Needs node/npm (the packages of package-lock.json go to node_modules/ here, gitignored) and
# Debian's chromium. Serves this folder on 127.0.0.1 only, for the one browser it starts.
set -euo pipefail
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
SOURCE=${1:?bag directory or ws:// URL}; OUT=${2:?output png}
case $SOURCE in
  ws://*) AT=""; WAIT=${3:-60};;
  *) BAG=$SOURCE; AT=${3:-120}; WAIT=${4:-60};;
esac
cd "$HERE"
[ -d node_modules/@foxglove/studio-base ] || npm ci --no-audit --no-fund --ignore-scripts
SERVE=$(mktemp -d)
trap 'kill "$SERVER" 2>/dev/null || true; rm -rf "$SERVE"' EXIT
ln -s "$HERE/index.html" "$HERE/host.js" "$HERE/node_modules" "$SERVE/"
[ -n "$AT" ] && ln -s "$(ls "$BAG"/*.mcap | head -1)" "$SERVE/bag.mcap"
ln -s "$ROOT/config/foxglove/usv.json" "$SERVE/layout.json"
PORT=$(python3 -c "import socket; s = socket.socket(); s.bind(('127.0.0.1', 0)); print(s.getsockname()[1])")
(cd "$SERVE" && exec python3 "$HERE/serve.py" "$PORT") &
SERVER=$!
B="http://127.0.0.1:$PORT"
if [ -z "$AT" ]; then
  node shot.mjs "$B/index.html?ds=foxglove-websocket&ds.url=$SOURCE&layoutId=usv" "$OUT" "$WAIT"
  echo "foxglove_screenshot: $OUT (live, $SOURCE)"
  exit 0
fi
TIME=$(python3 -c "import datetime, sys; print((datetime.datetime(1970, 1, 1) + datetime.timedelta(seconds=float(sys.argv[1]))).strftime('%Y-%m-%dT%H:%M:%S.000000000Z'))" "$AT")
node shot.mjs "$B/index.html?ds=remote-file&ds.url=$B/bag.mcap&layoutId=usv&time=$TIME" "$OUT" "$WAIT"
echo "foxglove_screenshot: $OUT (bag $BAG at t = $AT s)"

#!/usr/bin/env bash
# Run a campaign on Ray (see scripts/run_campaign.py --help):
#   scripts/run_campaign.sh SPEC [--address auto|HOST:PORT] [--num-cpus N] [--out DIR] [--check N]
# Sets up if needed; a local Ray instance binds 127.0.0.1 (discovery of the graph runs stays on this host).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
"$ROOT/scripts/setup.sh" >/dev/null
set +u; source "$ROOT/scripts/env.sh"; set -u
exec python "$ROOT/scripts/run_campaign.py" "$@"

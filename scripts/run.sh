#!/usr/bin/env bash
# The main job: the TUI on a simulated Crazyflie that carries the SNN firmware patch and the simulated
# deck (deck_sim: the real deck firmware built for this host), no hardware needed. The connect screen
# preselects the simulator; Enter connects.
set -euo pipefail
cd "$(dirname "$0")/.."
exec .venv/bin/groundstation --sim-deck tui "$@"

#!/usr/bin/env bash
# The main job, as the README promises it. It grows with the product: today it checks the installation
# (doctor); it becomes the offline pipeline, then the TUI on the simulated Crazyflie and deck.
set -euo pipefail
cd "$(dirname "$0")/.."
exec .venv/bin/groundstation doctor "$@"

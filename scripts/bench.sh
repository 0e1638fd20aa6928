#!/usr/bin/env bash
# Every benchmark that exists, each printing its own JSON figures (each compares against a baseline
# measured in the same run and reports the ratio or the real-time factor):
#   deck firmware: instructions per step (host callgrind, Cortex-M7 under QEMU), flash/RAM, wire budget;
#   training: forward+backward throughput of ours against the same network in snnTorch;
#   simulator: real-time factor of the stock PID, deck_sim in lock step and the deck code in process.
set -euo pipefail
cd "$(dirname "$0")/.."
echo "== deck firmware (make -C deck_firmware bench)"
if [[ -f deck_firmware/Makefile ]]; then make -s -C deck_firmware bench; fi
echo "== training (groundstation bench train --json)"
.venv/bin/groundstation bench train --json
echo "== simulator (python -m crazyflie_sim.speed_bench --deck)"
.venv/bin/python -m crazyflie_sim.speed_bench --deck

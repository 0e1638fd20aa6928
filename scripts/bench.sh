#!/usr/bin/env bash
# Every benchmark that exists, each printing its own JSON figures.
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ -f deck_firmware/Makefile ]]; then make -s -C deck_firmware bench; fi

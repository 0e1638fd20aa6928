#!/usr/bin/env bash
# One-shot, idempotent setup: system packages (when root), the .venv with the
# project installed editable, and the native host builds. Every README command
# runs this first, so a fresh clone needs nothing done by hand.
set -euo pipefail
cd "$(dirname "$0")/.."

log() { printf '[setup] %s\n' "$*" >&2; }

# --- system packages -------------------------------------------------------
# Native parts need g++ (host deck build), the Arm toolchain and QEMU (Cortex-M7
# parity), valgrind (instruction counts), socat/tmux (pty and terminal tests), chromium and its
# chromedriver (the web TUI's browser tests).
need_pkgs=()
command -v g++ >/dev/null                || need_pkgs+=(g++)
command -v make >/dev/null               || need_pkgs+=(make)
command -v arm-none-eabi-g++ >/dev/null  || need_pkgs+=(gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib)
command -v qemu-system-arm >/dev/null    || need_pkgs+=(qemu-system-arm)
command -v valgrind >/dev/null           || need_pkgs+=(valgrind)
command -v tmux >/dev/null               || need_pkgs+=(tmux)
command -v socat >/dev/null              || need_pkgs+=(socat)
command -v teensy_loader_cli >/dev/null  || need_pkgs+=(teensy-loader-cli)
command -v chromium >/dev/null           || need_pkgs+=(chromium)
command -v chromedriver >/dev/null       || need_pkgs+=(chromium-driver)
if ((${#need_pkgs[@]})); then
  if [[ $(id -u) -eq 0 ]] && command -v apt-get >/dev/null; then
    log "installing Debian packages: ${need_pkgs[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends "${need_pkgs[@]}" >/dev/null
  else
    log "missing system tools (${need_pkgs[*]}); install them with apt-get as root."
    log "the tests that need them will fail; 'groundstation doctor' lists what is missing."
  fi
fi

# --- Python environment ----------------------------------------------------
PY=""
for cand in python3.13 python3.12 python3.11 python3; do
  if command -v "$cand" >/dev/null && "$cand" -c 'import sys; sys.exit(sys.version_info < (3, 11))'; then
    PY=$cand; break
  fi
done
[[ -n $PY ]] || { log "Python >= 3.11 is required"; exit 1; }

stamp=.venv/.setup-stamp
want=$(cat pyproject.toml | sha256sum | cut -d' ' -f1)
if [[ ! -x .venv/bin/python ]]; then
  log "creating .venv with $PY"
  "$PY" -m venv .venv
fi
if [[ ! -f $stamp || $(cat "$stamp") != "$want" ]]; then
  log "installing the project and its pinned dependencies into .venv"
  .venv/bin/python -m pip install -q --upgrade pip >/dev/null
  .venv/bin/python -m pip install -q -e '.[dev]'
  echo "$want" > "$stamp"
fi

# --- native host builds ----------------------------------------------------
for dir in deck_firmware cf_firmware_patch; do
  if [[ -f $dir/Makefile ]] && command -v g++ >/dev/null; then
    log "building $dir (host)"
    make -s -C "$dir" host >/dev/null
  fi
done
log "ready"

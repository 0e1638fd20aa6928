#!/usr/bin/env bash
# Builds (idempotently) the virtual environment of a NIR cross-check consumer simulator, outside the
# repository: these are development tools, never runtime dependencies of the project.
#
#   scripts/nir_consumer_venv.sh CONSUMER [VENV_DIR]
#     CONSUMER  spyx      Spyx 1.0.0 (JAX 0.10.2, Flax 0.12.8)
#               snntorch  snnTorch 1.0.0 with nirtorch 2.6 (torch 2.13.0 CPU from this machine's wheels)
#     VENV_DIR  default: $NIR_CONSUMER_VENV_DIR/CONSUMER, else /tmp/nir-consumer-venv-CONSUMER
#
# Both use nir 1.0.8, the version the project's .venv writes with. Prints the venv's python on the last
# line of stdout and exits 0, or exits non-zero with the reason on stderr (the tests then skip).
set -euo pipefail
consumer=${1:-}
case $consumer in
  spyx) pins=(spyx==1.0.0 jax==0.10.2 jaxlib==0.10.2 flax==0.12.8 nir==1.0.8 numpy h5py); probe='import spyx.nir' ;;
  snntorch) pins=(torch==2.13.0 nir==1.0.8 nirtorch==2.6 snntorch==1.0.0 numpy h5py); probe='import snntorch.import_nir' ;;
  *) echo "usage: $0 spyx|snntorch [VENV_DIR]" >&2; exit 2 ;;
esac
venv=${2:-${NIR_CONSUMER_VENV_DIR:-/tmp}/nir-consumer-venv-$consumer}
[[ -n ${NIR_CONSUMER_VENV_DIR:-} && -z ${2:-} ]] && venv=$NIR_CONSUMER_VENV_DIR/$consumer
stamp="$venv/.nir-consumer-stamp"
want="${pins[*]}"

if [[ -x $venv/bin/python && -f $stamp && $(cat "$stamp") == "$want" ]]; then
  echo "$venv/bin/python"
  exit 0
fi
py=""
for cand in python3.11 python3.12 python3.13 python3; do
  if command -v "$cand" >/dev/null && "$cand" -c 'import sys; sys.exit(sys.version_info < (3, 11))'; then
    py=$cand; break
  fi
done
[[ -n $py ]] || { echo "nir_consumer_venv: no python >= 3.11 found" >&2; exit 3; }
if [[ ! -x $venv/bin/python ]]; then
  "$py" -m venv "$venv" >&2 || { echo "nir_consumer_venv: cannot create a venv at $venv" >&2; exit 3; }
fi
"$venv/bin/python" -m pip install -q "${pins[@]}" >&2 \
  || { echo "nir_consumer_venv: pip could not install ${pins[*]}" >&2; exit 4; }
"$venv/bin/python" -c "$probe" >&2 \
  || { echo "nir_consumer_venv: the installed $consumer does not import" >&2; exit 5; }
echo "$want" > "$stamp"
echo "$venv/bin/python"

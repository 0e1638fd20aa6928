#!/usr/bin/env python3
"""Write the C header of a weight blob with the project's one generator, ``training.snn.c_header``.

    blob_header.py BLOB OUT.h NAME

NAME is the array's C identifier; the header also defines ``<NAME>_SIZE``, ``<NAME>_CRC32`` and the
blob's shape (``<NAME>_UNITS_P/_I/_D``), so the builds can ``static_assert`` that it fits the compiled
``SNN_UNITS_*``. The blob is validated first (a bad one stops the build with the reason); the header is
written to a temporary file and renamed, so an interrupted build never leaves half a header.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]


def main(argv: list[str]) -> int:
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    blob_path, out_path, name = Path(argv[0]), Path(argv[1]), argv[2]
    sys.path.insert(0, str(REPO_ROOT))  # the training package, also without an installed venv
    from neurocf_common.errors import UserFacingError
    from training.snn.c_header import c_header

    try:
        blob = blob_path.read_bytes()
    except OSError as exc:
        print(f"blob_header: cannot read {blob_path}: {exc.strerror}", file=sys.stderr)
        return 2
    try:
        text = c_header(blob, name, source=os.path.relpath(blob_path.resolve(), REPO_ROOT))
    except (UserFacingError, ValueError) as exc:
        print(f"blob_header: {blob_path}: {exc}", file=sys.stderr)
        return 2
    out_path.parent.mkdir(parents=True, exist_ok=True)
    tmp = out_path.with_name(out_path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(out_path)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

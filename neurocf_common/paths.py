"""Where things are in a checkout: the repository root, the native build outputs and the shipped models.

The project runs from its checkout (``make setup`` installs it editable and builds the native parts), so
every path is relative to the root found here, once. Native outputs are built by ``make setup`` (the deck
firmware's and the patch's Makefiles); nothing here builds anything, and a missing output is reported by
the code that needs it, with the command that builds it.
"""

from __future__ import annotations

from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent

DECK_FIRMWARE = REPO_ROOT / "deck_firmware"
DECK_HOST_BUILD = DECK_FIRMWARE / "build" / "host"
DECK_SIM = DECK_HOST_BUILD / "deck_sim"
DECK_REPLAY = DECK_HOST_BUILD / "deck_replay"
DECK_INPROC_LIBRARY = DECK_HOST_BUILD / "libdeck_inproc.so"

CF_PATCH = REPO_ROOT / "cf_firmware_patch"
CF_PATCH_BUILD = CF_PATCH / "build"
SNN_LINK_LIBRARY = CF_PATCH_BUILD / "libsnnlink.so"
SNN_FAILSAFE_LIBRARY = CF_PATCH_BUILD / "libsnnfailsafe.so"

MODELS = REPO_ROOT / "models"
DEFAULT_MODEL = MODELS / "default"
DEFAULT_MODEL_WEIGHTS = DEFAULT_MODEL / "weights.snnw"

SHARED_DATA = REPO_ROOT.parent / "shared" / "data"

BUILD_HINT = "run `make setup` in the repository (it builds the native parts)"

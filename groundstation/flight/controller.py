"""Which rate controller flies: the firmware patch's switch ``snn_ctl.enable`` (1 = SNN, 0 = stock PID).

On firmware without the patch the switch does not exist: the stock PID may still fly (with a note), the
SNN cannot. The switch's name can be overridden (``--controller-param``) for a firmware that names it
otherwise; its definition is ``cf_firmware_patch/variables.yaml``.
"""

from __future__ import annotations

from groundstation.crazyflie.params import has_param, set_param
from neurocf_common.errors import UserFacingError

CONTROLLER_PARAM = "snn_ctl.enable"  # the firmware patch's master switch (cf_firmware_patch/variables.yaml)
CONTROLLER_VALUES = {"snn": 1, "pid": 0}


def select_controller(cf, controller: str, param: str = CONTROLLER_PARAM) -> str:
    """Switch the rate controller; returns a note when the stock PID is used on unpatched firmware."""
    if not has_param(cf, param):
        if controller == "pid":
            return f"the firmware has no {param}: flying its stock PID"
        raise UserFacingError(
            f"cannot fly the SNN: the firmware has no parameter {param} (flash the patched firmware,"
            " or name the switch with --controller-param)"
        )
    set_param(cf, param, CONTROLLER_VALUES[controller])
    return ""

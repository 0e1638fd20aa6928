"""Which rate controller flies: the firmware patch's switch ``snn_ctl.enable`` (1 = SNN, 0 = stock PID).

The SNN is a hook inside the PID controller's rate loop, so it flies only while the PID controller is in
force. The patch logs the controller in force after auto-select as ``snn_link.ctrl`` (1 PID, 2
Mellinger, 3 INDI, 4 Brescianini, 5 Lee, 6 out of tree) and reports ``snn_link.status`` 7 otherwise;
``require_pid_controller`` refuses an SNN flight then, naming the controller and the fix. On a patch too
old to log it, ``stabilizer.controller`` is read instead (0 is auto-select, the PID by default).

On firmware without the patch the switch does not exist: the stock PID may still fly (with a note), the
SNN cannot. The switch's name can be overridden (``--controller-param``) for a firmware that names it
otherwise; its definition is ``cf_firmware_patch/variables.yaml``.
"""

from __future__ import annotations

from groundstation.crazyflie.params import get_param, has_log, has_param, read_log_once, set_param
from neurocf_common.errors import UserFacingError

CONTROLLER_PARAM = "snn_ctl.enable"  # the firmware patch's master switch (cf_firmware_patch/variables.yaml)
CONTROLLER_VALUES = {"snn": 1, "pid": 0}
CONTROLLER_IN_FORCE_LOG = "snn_link.ctrl"
CONTROLLER_NAMES = {1: "PID", 2: "Mellinger", 3: "INDI", 4: "Brescianini", 5: "Lee", 6: "out-of-tree"}
PID_CONTROLLER = 1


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


def controller_in_force(cf) -> int | None:
    """The controller in force after auto-select (``snn_link.ctrl``; on an older patch resolved from
    ``stabilizer.controller``), or None when the firmware says neither."""
    if has_log(cf, CONTROLLER_IN_FORCE_LOG):
        return int(read_log_once(cf, CONTROLLER_IN_FORCE_LOG))
    if has_param(cf, "stabilizer.controller"):
        chosen = int(float(get_param(cf, "stabilizer.controller")))
        return PID_CONTROLLER if chosen == 0 else chosen
    return None


def require_pid_controller(cf) -> None:
    """Refuse an SNN flight when the PID controller is not in force (the SNN would never drive)."""
    in_force = controller_in_force(cf)
    if in_force is None or in_force == PID_CONTROLLER:
        return
    name = CONTROLLER_NAMES.get(in_force, f"controller {in_force}")
    raise UserFacingError(
        f"cannot fly the SNN: the controller in force is {name} (snn_link.ctrl = {in_force}), and the SNN"
        " only flies inside the PID controller; set stabilizer.controller = 1 (PID) or 0 (auto-select)"
    )

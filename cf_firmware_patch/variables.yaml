# Every log variable and parameter the firmware patch adds, machine-readable.
# The human-readable table is docs/cf-patch-variables.md; tests/cf_patch checks that both match each
# other and the LOG_ADD/PARAM_ADD registrations of src/snn_teensy_deck.c.
#   kind: log | param (read-write) | param_ro (read-only)
#   type: the C type (cflib's TOC ctype)
#   default: the value at boot (parameters only)
#   origin: authors = name and type kept from the authors' flown firmware (their cflib TOC cache);
#           patch = new in this patch
version: 1
variables:
  - {group: deck, name: bcTeensy, type: uint8_t, kind: param_ro, default: 0, origin: authors,
     meaning: "1 when the SNN deck driver is running (forced on: the deck has no ID memory)"}
  - {group: snn_ctl, name: enable, type: uint8_t, kind: param, default: 0, origin: patch,
     meaning: "master switch: 1 lets the SNN drive the enabled axes, 0 keeps the stock rate PID"}
  - {group: snn_ctl, name: enRoll, type: uint8_t, kind: param, default: 1, origin: patch,
     meaning: "1: the SNN drives roll (while enable = 1)"}
  - {group: snn_ctl, name: enPitch, type: uint8_t, kind: param, default: 1, origin: patch,
     meaning: "1: the SNN drives pitch (while enable = 1)"}
  - {group: snn_ctl, name: enYaw, type: uint8_t, kind: param, default: 0, origin: patch,
     meaning: "1: the SNN drives yaw; 0 (default): yaw stays on the PID"}
  - {group: snn_ctl, name: gain, type: float, kind: param, default: 1.0, origin: patch,
     meaning: "output gain: torque = gain * (P + I + D) of the deck's reply"}
  - {group: snn_ctl, name: torqueMax, type: float, kind: param, default: 32767.0, origin: patch,
     meaning: "a torque beyond +-torqueMax (rate-PID units) on an enabled axis rejects the reply"}
  - {group: snn_ctl, name: recoverN, type: uint16_t, kind: param, default: 10, origin: patch,
     meaning: "consecutive good replies before the SNN drives (at start and after any fallback)"}
  - {group: snn_ctl, name: trackErrMax, type: float, kind: param, default: 0.0, origin: patch,
     meaning: "rate tracking error (deg/s) that trips a latched fallback; 0 disables the monitor"}
  - {group: snn_ctl, name: trackErrN, type: uint16_t, kind: param, default: 25, origin: patch,
     meaning: "consecutive periods above trackErrMax that trip the fallback"}
  - {group: snn_ctl, name: stream, type: uint8_t, kind: param, default: 0, origin: patch,
     meaning: "1 streams rate setpoints and rates at 500 Hz on the app channel (docs/appchannel-stream.md)"}
  - {group: snn_pid, name: rollrate_p, type: float, kind: log, origin: authors,
     meaning: "deck's roll-rate P term of the reply used this period (0 when none is fresh)"}
  - {group: snn_pid, name: rollrate_i, type: float, kind: log, origin: authors,
     meaning: "deck's roll-rate I term"}
  - {group: snn_pid, name: rollrate_d, type: float, kind: log, origin: authors,
     meaning: "deck's roll-rate D term"}
  - {group: snn_pid, name: pitchrate_p, type: float, kind: log, origin: authors,
     meaning: "deck's pitch-rate P term"}
  - {group: snn_pid, name: pitchrate_i, type: float, kind: log, origin: authors,
     meaning: "deck's pitch-rate I term"}
  - {group: snn_pid, name: pitchrate_d, type: float, kind: log, origin: authors,
     meaning: "deck's pitch-rate D term"}
  - {group: snn_pid, name: yawrate_p, type: float, kind: log, origin: authors,
     meaning: "deck's yaw-rate P term"}
  - {group: snn_pid, name: yawrate_i, type: float, kind: log, origin: authors,
     meaning: "deck's yaw-rate I term"}
  - {group: snn_pid, name: yawrate_d, type: float, kind: log, origin: authors,
     meaning: "deck's yaw-rate D term"}
  - {group: snn_pid, name: status, type: uint8_t, kind: log, origin: authors,
     meaning: "status byte of the deck's newest reply (CFDECK_STATUS_* bits, docs/uart-protocol.md)"}
  - {group: pid_rate, name: roll_output, type: int16_t, kind: log, origin: authors,
     meaning: "stock rate PID roll output, before the SNN override"}
  - {group: pid_rate, name: roll_output_snn, type: int16_t, kind: log, origin: authors,
     meaning: "SNN roll torque gain * (P + I + D), saturated to +-32767"}
  - {group: pid_rate, name: pitch_output, type: int16_t, kind: log, origin: authors,
     meaning: "stock rate PID pitch output, before the SNN override"}
  - {group: pid_rate, name: pitch_output_snn, type: int16_t, kind: log, origin: authors,
     meaning: "SNN pitch torque"}
  - {group: pid_rate, name: yaw_output, type: int16_t, kind: log, origin: patch,
     meaning: "stock rate PID yaw output, before the SNN override and the controller's yaw negation"}
  - {group: pid_rate, name: yaw_output_snn, type: int16_t, kind: log, origin: patch,
     meaning: "SNN yaw torque"}
  - {group: snn_link, name: active, type: uint8_t, kind: log, origin: patch,
     meaning: "axes the SNN drove this period: bit 0 roll, bit 1 pitch, bit 2 yaw (0: all PID)"}
  - {group: snn_link, name: status, type: uint8_t, kind: log, origin: patch,
     meaning: "link status: 0 no deck, 1 OK, 2 timeout, 3 recovering, 4 bad data, 5 deck idle, 6 tracking trip, 7 not PID"}
  - {group: snn_link, name: tauRoll, type: int16_t, kind: log, origin: patch,
     meaning: "roll torque applied to the mixer (rate-PID units)"}
  - {group: snn_link, name: tauPitch, type: int16_t, kind: log, origin: patch,
     meaning: "pitch torque applied to the mixer"}
  - {group: snn_link, name: tauYaw, type: int16_t, kind: log, origin: patch,
     meaning: "yaw torque applied, before the controller's yaw negation"}
  - {group: snn_link, name: rtt, type: uint16_t, kind: log, origin: patch,
     meaning: "round-trip time of the newest on-time reply, us (saturates at 65535)"}
  - {group: snn_link, name: badFrames, type: uint32_t, kind: log, origin: patch,
     meaning: "frames rejected by the parser (CRC or header errors)"}
  - {group: snn_link, name: timeouts, type: uint32_t, kind: log, origin: patch,
     meaning: "requests not answered before the next request (counted once a deck has answered)"}
  - {group: snn_link, name: stale, type: uint32_t, kind: log, origin: patch,
     meaning: "valid replies dropped as late (they answer a request that is no longer current)"}
  - {group: snn_link, name: dup, type: uint32_t, kind: log, origin: patch,
     meaning: "valid replies dropped as duplicates of an answered request"}
  - {group: snn_link, name: rejected, type: uint32_t, kind: log, origin: patch,
     meaning: "periods whose fresh reply was not finite or beyond torqueMax"}
  - {group: snn_link, name: fallbacks, type: uint32_t, kind: log, origin: patch,
     meaning: "transitions from SNN authority back to the PID"}
  - {group: snn_link, name: txDrop, type: uint32_t, kind: log, origin: patch,
     meaning: "requests not queued for the UART (TX queue full)"}
  - {group: snn_link, name: streamDrop, type: uint32_t, kind: log, origin: patch,
     meaning: "app-channel stream packets dropped (TX queue or radio queue full)"}
  - {group: snn_link, name: ctrl, type: uint8_t, kind: log, origin: patch,
     meaning: "controller in force after auto-select (controllerGetType(): 1 PID, 2 Mellinger, 3 INDI, 4 Brescianini, 5 Lee, 6 out-of-tree); the SNN drives only under 1"}
  - {group: snn_safe, name: landMs, type: uint16_t, kind: param, default: 500, origin: patch,
     meaning: "link-loss failsafe: an armed flight with the radio link lost (crtpIsConnected() false) for this long lands; 0 disables"}
  - {group: snn_safe, name: arm, type: uint8_t, kind: param, default: 0, origin: patch,
     meaning: "link-loss failsafe: 1 arms every flight (the ground station's explicit arming); 0 arms a flight only once it has had the radio link up while flying"}
  - {group: snn_safe, name: state, type: uint8_t, kind: log, origin: patch,
     meaning: "link-loss failsafe: 0 idle, 1 watching the link in flight, 2 landing, 3 landed after a loss, 4 flying unarmed (no radio link yet in this flight)"}

name: flight
description: >
  What a flight test records at 100 Hz: the controller's position target and the state estimate (lead
  block), attitude and body rates, both rate controllers' P, I and D terms and which axes the SNN drove
  (snn_link.active, snn_link.status) where the firmware has them.
period_ms: 10
variables:
  - ctrltarget.x
  - ctrltarget.y
  - ctrltarget.z
  - stateEstimate.x
  - stateEstimate.y
  - stateEstimate.z
  - stabilizer.roll
  - stabilizer.pitch
  - stabilizer.yaw
  - gyro.x
  - gyro.y
  - gyro.z
  - {name: pid_rate.roll_outP, optional: true}
  - {name: pid_rate.roll_outI, optional: true}
  - {name: pid_rate.roll_outD, optional: true}
  - {name: pid_rate.pitch_outP, optional: true}
  - {name: pid_rate.pitch_outI, optional: true}
  - {name: pid_rate.pitch_outD, optional: true}
  - {name: snn_pid.rollrate_p, optional: true}
  - {name: snn_pid.rollrate_i, optional: true}
  - {name: snn_pid.rollrate_d, optional: true}
  - {name: snn_pid.pitchrate_p, optional: true}
  - {name: snn_pid.pitchrate_i, optional: true}
  - {name: snn_pid.pitchrate_d, optional: true}
  - {name: snn_link.active, optional: true}
  - {name: snn_link.status, optional: true}

name: rates
description: The rate loop at 100 Hz, body rates against their setpoints (deg/s).
period_ms: 10
variables:
  - gyro.x
  - gyro.y
  - gyro.z
  - controller.rollRate
  - controller.pitchRate
  - controller.yawRate

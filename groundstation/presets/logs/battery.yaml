name: battery
description: Battery voltage and power state once a second.
period_ms: 1000
variables:
  - pm.vbat
  - pm.state

name: paper-step
description: >
  The paper's position test: take off to 1.0 m in 2 s, hold, step 0.5 m in x in 2 s, hold 8 s, step back
  in 2 s, hold, land in 2 s.
controller: snn
position_source: onboard
repetitions: 1
steps:
  - {takeoff: {height: 1.0, duration: 2.0}}
  - {hold: 3.0}
  - {go_to: {x: 0.5, y: 0.0, z: 1.0, duration: 2.0}, measure: true}
  - {hold: 8.0}
  - {go_to: {x: 0.0, y: 0.0, z: 1.0, duration: 2.0}}
  - {hold: 3.0}
  - {land: {duration: 2.0}}

name: hover
description: Take off to 0.5 m, hover 10 s, land. A first check that a controller flies at all.
controller: pid
position_source: onboard
repetitions: 1
steps:
  - {takeoff: {height: 0.5, duration: 2.0}}
  - {hold: 10.0}
  - {land: {duration: 2.0}}

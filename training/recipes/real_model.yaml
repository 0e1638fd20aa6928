# The recipe behind `make train-real` (models/real/): `python -m training.recipes.real_model --data-root
# SUITE`, SUITE = the authors' flight suite (../shared/data/crazyflie-suite). The training config is the
# `real` preset (real.yaml, which also lists the flights held out for the evaluation and why some flights
# are not used); the flights below are the training flights, two of which (the preset's val_flights)
# serve early stopping.
name: real
# Fixed on purpose: model.json (and so the blob's model_id) must not depend on when the recipe ran.
created: "2026-12-13T00:00:00Z"
flights:
  - snn_flown/log03
  - snn_flown/log04
  - snn_flown/log05
  - pid_flown/log00
  - pid_flown/log01
  - pid_flown/log03
  - pid_flown/log04
train:
  preset: real

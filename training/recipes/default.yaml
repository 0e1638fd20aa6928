# The shipped default model (models/default/): trained on synthetic flights only, so it can be rebuilt
# anywhere, bit for bit: `python -m training.recipes.default_model` (a few minutes on a 2-core CPU).
name: default
# Fixed on purpose: model.json (and so the blob's model_id) must not depend on when the recipe ran.
created: "2026-12-13T00:00:00Z"
synthetic:
  seed: 2023
  n_flights: 8
  duration_s: 20.0
  kind: mixed
train:
  preset: quick
  seed: 1
  epochs: 16
  batches_per_epoch: 16
  patience: 5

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
  # Flies in closed loop (docs/training.md, "readout_tau"): stratified draws, short P and D readout
  # leaks, D trained on its 20 Hz control band.
  rng_kind: ctrhash32s
  readout_tau: {p: 0.2, d: 0.3}
  d_target_cutoff_hz: 20.0

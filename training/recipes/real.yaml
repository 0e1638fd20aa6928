# `groundstation train --preset real`: the training config of `make train-real` (models/real/, recipe
# real_model.yaml), trained on the authors' real flights (../shared/data/crazyflie-suite). The recipe
# lists the training flights:
#   snn_flown/log03 log04 log05, pid_flown/log00 log01 log03 log04
# and holds out, for the evaluation against the authors' network (never seen in training or validation):
#   snn_flown/log06 log07, pid_flown/log05 log06
# (snn_flown/log00 and log02 end in a crash before 5 s of scored flight, log01 and pid_flown/log09 are
# empty: no usable window.)
# Early stopping uses two of the training flights (below), one of each kind.
# Against the default recipe: a loss term on P + I + D (loss_sum) and τ_D = 0.5 instead of 0.3, both
# against the D path's sampling noise, which the raw sum pays for in full (docs/training.md, "Real
# flights"); 45 epochs, as the validation loss still falls at 30.
epochs: 45
batches_per_epoch: 24
val_max_steps: 3000
patience: 10
val_flights: [snn_flown/log05, pid_flown/log04]
rng_kind: ctrhash32s
readout_tau: {p: 0.2, d: 0.5}
d_target_cutoff_hz: 20.0
loss_sum: 1.0

"""Recording datasets from a live link (docs/recording.md): the 500 Hz app-channel stream of the firmware
patch (``training`` preset) or cflib log blocks (``monitoring`` preset), crash-safe on disk."""

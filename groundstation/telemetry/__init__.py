"""Log configurations: YAML presets, validation against the log TOC, splitting into cflib blocks, and a
session that runs the blocks and merges their samples (docs/telemetry.md)."""

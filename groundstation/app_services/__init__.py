"""UI-free services the TUI needs that the core does not offer as one call: the live dashboard telemetry
(ring buffers), the URI history, the parameter table, the pre-flight checklist, dataset browsing, the
deck tab's steps and training from the UI. Nothing here imports Textual, so
each service is usable (and tested) without the UI."""

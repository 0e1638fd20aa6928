"""Flight tests: sequences, the runner and its safety rules, run files, metrics and reports
(docs/flight-tests.md)."""

"""One module per tab of the TUI; each pane composes its widgets and calls the core."""

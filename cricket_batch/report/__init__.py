"""Reports from result files: figures, filmstrips, RESULTS.md."""

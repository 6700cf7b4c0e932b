"""The evaluation core: configuration, rows, scoring, runs (local and Ray), summaries, reports."""

"""Hostile and careless inputs: one line, one exit code, nothing lost or mixed on disk (issue 14)."""

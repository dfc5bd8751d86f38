"""The lowest room: errors, checks, units (eq. 3.1-3.5), geometry, YAML, files, saved runs."""

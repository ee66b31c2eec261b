"""Variable tables of the project's FMUs (importable without pythonfmu)."""

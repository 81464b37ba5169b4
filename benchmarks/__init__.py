"""Performance benchmarks; each writes its figures to benchmarks/results/<name>.json."""

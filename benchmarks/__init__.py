"""rankine's benchmarks: ``python -m benchmarks NAME [options]`` (see __main__.py)."""

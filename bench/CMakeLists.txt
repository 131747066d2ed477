# Benchmarks are added as they are written.

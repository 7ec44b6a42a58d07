# Benchmarks: speed of the library's kernels, FQI and the daemons, printed beside references.

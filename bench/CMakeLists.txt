# Benchmarks: programs that print their figures (phase timings, peak memory, ratios).

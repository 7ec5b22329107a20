"""The benchmarks behind scripts/bench.py and the other bench scripts."""

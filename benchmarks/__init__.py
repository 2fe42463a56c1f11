"""atlasjax benchmark suite: `python -m benchmarks [--quick] [--json FILE]`.

Every case is a ratio of two timings measured side by side in the same run (see
benchmarks/README.md). Each timed function is compiled first (compile time reported
separately), called once to warm up, then timed with `block_until_ready`.
"""

"""The benchmarks: throughput figures of grasp6d on this machine, outside the installed package.

Each module has `main(argv) -> int`; run one as `grasp6d bench NAME` (from a source checkout) or
`python -m benchmarks.bench_NAME` from the checkout's root.
"""

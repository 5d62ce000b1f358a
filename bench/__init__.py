"""Benchmarks for `make bench`: medians and ratios against peers measured in the same run."""

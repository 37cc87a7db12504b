"""Timing helper shared by the benchmark scripts."""

import time


def best_of(repeat, function):
    """Smallest wall time of ``repeat`` calls [s], and the last result."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return min(times), result

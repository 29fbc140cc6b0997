"""Proof that a call releases the GIL: a second Python thread must make progress while the
call is in its middle half (a call holding the GIL would stop that thread completely)."""
import threading
import time


def ticks_during(call):
    """Runs call(); returns (its result, progress stamps of the other thread in its middle half)."""
    stamps, done = [], threading.Event()

    def count():
        i = 0
        while not done.is_set():
            i += 1
            if i % 64 == 0:
                stamps.append(time.perf_counter())

    th = threading.Thread(target=count)
    th.start()
    while not stamps:  # the counter is running
        time.sleep(0.001)
    t0 = time.perf_counter()
    result = call()
    t1 = time.perf_counter()
    done.set()
    th.join()
    lo, hi = t0 + 0.25 * (t1 - t0), t0 + 0.75 * (t1 - t0)
    return result, sum(lo <= s <= hi for s in stamps)


def most_ticks_during(call, attempts=3, enough=10):
    """ticks_during(call) up to `attempts` times, until the other thread advanced more than
    `enough` times: on a loaded machine (two cores, the call on both) the scheduler can leave
    that thread waiting through one whole call, but a call holding the GIL stops it in every
    attempt. Returns (the last result, the most ticks seen)."""
    best, result = -1, None
    for _ in range(attempts):
        result, ticks = ticks_during(call)
        best = max(best, ticks)
        if best > enough:
            break
    return result, best

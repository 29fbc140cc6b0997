"""One Model shared by Python threads, a State each: the same results as sequential runs; the
GIL is released during run; one State used by two runs at once is an error, not a race."""
import threading

import numpy as np
import mmism
from gil_probe import most_ticks_during


def same(a, b):
    np.testing.assert_array_equal(a.depth, b.depth)
    np.testing.assert_array_equal(a.labels, b.labels)
    assert len(a.people) == len(b.people)
    for p, q in zip(a.people, b.people):
        np.testing.assert_array_equal(p["keypoints"], q["keypoints"])
    for k in ("score", "center", "size", "heading", "centroid", "axes", "lengths", "label"):
        np.testing.assert_array_equal(a.boxes[k], b.boxes[k])


def test_threads_equal_sequential(model, scene):
    frames = [mmism.read_frame(scene, ts) for ts in mmism.list_frames(scene)[:2]]
    tasks = "depth,seg,pose,det"
    sequential = [model.run(f, tasks=tasks, state=model.new_state()) for f in frames]
    results, errors = [[None, None], [None, None]], []

    def work(i):
        try:
            s = model.new_state()
            for k in range(2):
                results[i][k] = model.run(frames[i], tasks=tasks, state=s)
        except Exception as e:  # reported below; an exception in a thread is otherwise lost
            errors.append(e)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    for i in range(2):
        for k in range(2):
            same(results[i][k], sequential[i])


def test_gil_released_during_run(model, scene):
    f = mmism.read_frame(scene, mmism.list_frames(scene)[0])
    s = model.new_state()
    r, ticks = most_ticks_during(lambda: model.run(f, tasks="depth,seg,det", state=s))
    assert r.depth is not None
    assert ticks > 10, f"the other thread advanced {ticks} times in the middle of run"


def test_one_state_two_runs_at_once(model, scene):
    f = mmism.read_frame(scene, mmism.list_frames(scene)[0])
    s = model.new_state()
    done, errors = threading.Event(), []

    def busy():
        try:
            for _ in range(3):
                model.run(f, tasks="depth,seg", state=s)
        except mmism.Error as e:  # the main thread's run may hold the State first
            errors.append(str(e))
        finally:
            done.set()

    t = threading.Thread(target=busy)
    t.start()
    while not done.is_set():
        try:
            model.run(f, tasks="depth", state=s)
        except mmism.Error as e:
            errors.append(str(e))
            break
    t.join()
    assert errors and "State is in use by a run on another thread" in errors[0]


def test_probe_sees_a_call_holding_the_gil():
    # sorted() of floats runs in C without releasing the GIL: the probe must report no progress,
    # or the two tests above could not fail (they retry: every attempt must see none).
    data = list(np.random.default_rng(0).random(1_500_000))
    _, ticks = most_ticks_during(lambda: sorted(data))
    assert ticks == 0

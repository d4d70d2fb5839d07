"""Speed of the Python package (the README's figures): run with `python3 python/bench/speed.py`.

1. Step overhead of `SliderEnv.step` over the Rust pipeline: the same commanded twin
   (built-in hold_noload, zero wrench) stepped N ticks from Python through
   `SliderEnv.step`, against N ticks of the same Rust loop with no Python in it
   (`_native._rust_ticks_per_s`). Best of 15 interleaved rounds (a shared, noisy machine).
2. Vector environment of 64 twins: `SliderVecEnv.step` on a pool of 1 thread, then of 2
   threads; best of 7 interleaved rounds of 20 steps each.
"""

import time

import numpy as np

import slider_twin as st
from slider_twin import _native
from slider_twin.gym import SliderEnv, SliderVecEnv


def best(f, rounds=5):
    return min(f() for _ in range(rounds))


def step_overhead(ticks=500, rounds=15):
    s = st.Scenario.builtin("hold_noload")
    env = SliderEnv(s)
    a = np.zeros(3)

    def python_loop():
        env.reset()
        t0 = time.perf_counter()
        for _ in range(ticks):
            env.step(a)
        return (time.perf_counter() - t0) / ticks

    # interleaved rounds, so that both see the same load; the best of each
    rust, py = [], []
    for _ in range(rounds):
        rust.append(_native._rust_ticks_per_s(s, ticks))
        py.append(python_loop())
    return min(rust), min(py)


def vec_scaling(n=64, steps=20, rounds=7):
    s = st.Scenario.builtin("hold_noload")
    out = {}
    for threads in (1, 2):
        vec = SliderVecEnv(s, n, threads=threads)
        a = np.zeros((n, 3))

        # the twins and actions bound now: a closure would see the last loop's
        def loop(vec=vec, a=a):
            vec.reset()
            t0 = time.perf_counter()
            for _ in range(steps):
                vec.step(a)
            return (time.perf_counter() - t0) / steps

        out[threads] = loop
    # interleaved rounds, the best of each
    t1 = min(out[1]() for _ in range(1))
    best1, best2 = [], []
    for _ in range(rounds):
        best1.append(out[1]())
        best2.append(out[2]())
    return {1: min(best1 + [t1]), 2: min(best2)}


if __name__ == "__main__":
    import os
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    rust, py = step_overhead()
    print(f"Rust pipeline: {rust * 1e6:.1f} us/tick; SliderEnv.step: {py * 1e6:.1f} us/tick; "
          f"overhead {(py - rust) * 1e6:.2f} us/tick")
    v = vec_scaling()
    print(f"SliderVecEnv(64): 1 thread {v[1] * 1e3:.2f} ms/step, 2 threads {v[2] * 1e3:.2f} ms/step, "
          f"speed-up {v[1] / v[2]:.2f}x")

"""Speed of the Python package (the README's figures): run with `python3 python/bench/speed.py`.

1. Step overhead of `SliderEnv.step` over the Rust pipeline: the same commanded twin
   (built-in hold_noload, zero wrench) stepped N ticks from Python through
   `SliderEnv.step`, against N ticks of the same Rust loop with no Python in it
   (`_native._rust_ticks_per_s`). Best of 15 interleaved rounds (a shared, noisy machine).
2. Vector environment of 64 twins: `SliderVecEnv.step` on a pool of 1 thread, then of 2
   threads, 100 steps each, in 9 rounds; each round is bracketed by a control that measures
   the machine's own 2-core speed-up (two busy processes against one), and the figure is
   taken over all rounds and over the rounds where the machine itself scaled (the
   control, itself Python with a process pool, reaches about 1.7-2.0x when both cores
   are free).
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


def _spin(n):
    s = 0
    for i in range(n):
        s += i
    return s


def machine_scaling(pool, n=1_500_000):
    """The machine's own 2-core speed-up at this moment: the same pure-Python loop twice
    in a row, then in two processes at once. On this VM a lone busy vCPU sometimes runs
    about twice as fast as two busy ones (the host's scheduling), and then no program
    scales; this control tells those moments apart."""
    t0 = time.perf_counter()
    _spin(n)
    _spin(n)
    serial = time.perf_counter() - t0
    t0 = time.perf_counter()
    pool.map(_spin, [n, n])
    return serial / (time.perf_counter() - t0)


def vec_scaling(n=64, steps=100, rounds=9):
    """64 twins stepped `steps` times on 1 thread, then on 2, then the machine control;
    `rounds` such triples. Returns a list of (t1, t2, control) per round."""
    import multiprocessing as mp
    s = st.Scenario.builtin("hold_noload")
    vecs = {th: SliderVecEnv(s, n, threads=th) for th in (1, 2)}
    a = np.zeros((n, 3))

    def loop(vec):
        vec.reset()
        t0 = time.perf_counter()
        for _ in range(steps):
            vec.step(a)
        return (time.perf_counter() - t0) / steps

    loop(vecs[1])
    loop(vecs[2])
    out = []
    with mp.Pool(2) as pool:
        pool.map(_spin, [1000, 1000])
        for _ in range(rounds):
            c0 = machine_scaling(pool)
            t1 = loop(vecs[1])
            t2 = loop(vecs[2])
            c1 = machine_scaling(pool)
            out.append((t1, t2, min(c0, c1)))
    return out


if __name__ == "__main__":
    import os
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    rust, py = step_overhead()
    print(f"Rust pipeline: {rust * 1e6:.1f} us/tick; SliderEnv.step: {py * 1e6:.1f} us/tick; "
          f"overhead {(py - rust) * 1e6:.2f} us/tick")
    v = vec_scaling()
    print("SliderVecEnv(64), one step; machine control = two busy processes against one:")
    for t1, t2, c in v:
        print(f"  1 thread {t1 * 1e3:.2f} ms, 2 threads {t2 * 1e3:.2f} ms: "
              f"speed-up {t1 / t2:.2f}x (machine control {c:.2f}x)")
    every = sorted(t1 / t2 for t1, t2, _ in v)
    print(f"speed-up over all {len(v)} rounds: median {every[len(every) // 2]:.2f}x, "
          f"range {every[0]:.2f}-{every[-1]:.2f}x")
    ok = sorted(t1 / t2 for t1, t2, c in v if c >= 1.5)
    if ok:
        print(f"speed-up in the {len(ok)} of {len(v)} rounds where the machine itself scaled "
              f">= 1.5x: median {ok[len(ok) // 2]:.2f}x, range {ok[0]:.2f}-{ok[-1]:.2f}x")
    else:
        print("the machine itself did not scale >= 1.5x in any round")

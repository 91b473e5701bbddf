"""Stepping from Python against the Rust loop, per physics step (issue 29: within 2× when the
traces are collected in Rust). Not a test: run by hand, it prints one ratio.

    python python/bench/step_bench.py [SCENARIO] [STEPS]

Both loops step the same scenario the same number of steps with every row collected in Rust
(`Simulation(collect=True)`): `sim.step()` called from a Python `for` loop, and
`sim.step(n)`, whose loop is in Rust (GIL released). The two are timed back to back in one
process (the ratio, not the absolute times, is the result: the machine is shared), each the
best of a few repetitions so that a scheduling hiccup in one does not decide the ratio.
"""

import sys
import time

import pneumatic_teleop as pt


def per_step(scenario, steps, python_loop):
    sim = pt.Simulation(scenario)
    t0 = time.perf_counter()
    if python_loop:
        step = sim.step
        for _ in range(steps):
            step()
    else:
        sim.step(steps)
    dt = time.perf_counter() - t0
    assert sim.steps == steps
    return dt / steps


def main():
    path = sys.argv[1] if len(sys.argv) > 1 else "assets/scenarios/wall_5m.toml"
    steps = int(sys.argv[2]) if len(sys.argv) > 2 else 3000
    sc = pt.load_scenario(path)
    reps = 3
    py = min(per_step(sc, steps, True) for _ in range(reps))
    rs = min(per_step(sc, steps, False) for _ in range(reps))
    print(f"scenario {path}, {steps} steps, best of {reps}")
    print(f"Python loop {py * 1e6:.2f} us/step, Rust loop {rs * 1e6:.2f} us/step")
    print(f"ratio Python/Rust = {py / rs:.3f}")


if __name__ == "__main__":
    main()

"""What one quadrants kernel launch costs on this machine, apart from the work it does.

Usage: python benchmarks/bench_launch.py [--threads 2] [--n 30000] [--repeat 2000]

Prints one table: a kernel with no work, one touching one field of n = 10 elements, the same with
16 field arguments, and both over n elements (the dam break's 30K), microseconds per launch
(mean over --repeat launches after one warm-up); then the one-field loop and a max reduction over n
run in parallel and serially on the calling thread (``qd.loop_config(serialize=True)``, what
``backend.serial`` picks for light kernels below ``backend.SERIAL_BELOW`` elements). A DFSPH step makes
about 50 launches.
"""
from __future__ import annotations

import argparse
import time

import quadrants as qd


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--n", type=int, default=30000)
    ap.add_argument("--repeat", type=int, default=2000)
    a = ap.parse_args()
    qd.init(arch=qd.cpu, cpu_max_num_threads=a.threads, log_level="error")
    fs = [qd.field(qd.f32, shape=a.n) for _ in range(16)]

    @qd.kernel
    def empty(n: qd.i32):
        for i in range(n):
            pass

    @qd.kernel
    def one(n: qd.i32, f0: qd.template()):
        for i in range(n):
            f0[i] += 1.0

    @qd.kernel
    def sixteen(n: qd.i32, f0: qd.template(), f1: qd.template(), f2: qd.template(), f3: qd.template(),
                f4: qd.template(), f5: qd.template(), f6: qd.template(), f7: qd.template(), f8: qd.template(),
                f9: qd.template(), f10: qd.template(), f11: qd.template(), f12: qd.template(),
                f13: qd.template(), f14: qd.template(), f15: qd.template()):
        for i in range(n):
            f0[i] += 1.0

    @qd.kernel
    def one_serial(n: qd.i32, f0: qd.template(), serial: qd.template()):
        qd.loop_config(serialize=serial)
        for i in range(n):
            f0[i] += 1.0

    @qd.kernel
    def most(n: qd.i32, f0: qd.template(), serial: qd.template()) -> qd.f32:
        m = 0.0
        qd.loop_config(serialize=serial)
        for i in range(n):
            qd.atomic_max(m, f0[i])
        return m

    rows = [("no work, n = 10", empty, (10,)), ("1 field, n = 10", one, (10, fs[0])),
            ("16 fields, n = 10", sixteen, (10, *fs)), (f"1 field, n = {a.n:,}", one, (a.n, fs[0])),
            (f"16 fields, n = {a.n:,}", sixteen, (a.n, *fs)),
            (f"1 field, n = {a.n:,}, parallel (serial False)", one_serial, (a.n, fs[0], False)),
            (f"1 field, n = {a.n:,}, serial", one_serial, (a.n, fs[0], True)),
            (f"max reduction, n = {a.n:,}, parallel", most, (a.n, fs[0], False)),
            (f"max reduction, n = {a.n:,}, serial", most, (a.n, fs[0], True))]
    print(f"| kernel ({a.threads} threads) | us per launch |\n|---|---|")
    for name, fn, args in rows:
        fn(*args)
        qd.sync()
        t = time.perf_counter()
        for _ in range(a.repeat):
            fn(*args)
        qd.sync()
        print(f"| {name} | {(time.perf_counter() - t) / a.repeat * 1e6:.1f} |")


if __name__ == "__main__":
    main()

"""Progress bars (tqdm) for long runs and batches of pictures: what the CLI and the benchmarks show."""
from __future__ import annotations

import sys
import time


def _interval(stream) -> float:
    return 0.1 if stream.isatty() else 10.0


class RunProgress:
    """A Simulation.run callback: a tqdm bar over simulated time (or over steps when ``total_time`` is
    None); in a non-TTY log it refreshes every 10 s instead of 0.1 s."""

    def __init__(self, total_time, total_steps, stream, desc: str | None = None):
        self.args = (total_time, total_steps, stream)
        self.desc = desc

    def on_start(self, sim):
        from tqdm import tqdm

        total_time, total_steps, stream = self.args
        tty = stream.isatty()
        self.by_steps = total_time is None
        self.first = sim.step_count
        self.bar = tqdm(total=total_steps if self.by_steps else round(total_time, 6), file=stream, desc=self.desc,
                        initial=0 if self.by_steps else round(sim.t, 6),
                        unit="step" if self.by_steps else "s", mininterval=_interval(stream),
                        bar_format=("{l_bar}{bar}| {n_fmt}/{total_fmt} steps [{elapsed}<{remaining}{postfix}]"
                                    if self.by_steps
                                    else "{l_bar}{bar}| t = {n:.3f}/{total:.3f} s [{elapsed}<{remaining}{postfix}]"),
                        dynamic_ncols=tty)
        self.t0 = time.perf_counter()

    def on_step(self, sim, stats):
        rate = (sim.step_count - self.first) / max(time.perf_counter() - self.t0, 1e-9)
        self.bar.set_postfix_str(f"{rate:.1f} steps/s, {sim.fluid.n} particles, dt {sim.dt:.2e}", refresh=False)
        if self.by_steps:
            self.bar.update(1)
        else:                                   # set n (summed float increments can overshoot the total)
            self.bar.n = min(round(sim.t, 6), self.bar.total)
            self.bar.update(0)

    def on_end(self, sim):
        self.bar.close()


def items_bar(what: str, unit: str = "item", stream=None):
    """A wrapper that shows a tqdm bar over an iterable (for ``progress=`` arguments)."""
    from tqdm import tqdm

    stream = stream or sys.stderr
    return lambda items: tqdm(items, desc=what, unit=unit, file=stream, mininterval=_interval(stream))

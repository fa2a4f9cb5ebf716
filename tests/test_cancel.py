"""Ctrl-C stops a long batch within a second or two (it used to wait for the batch's end)."""

from __future__ import annotations

import os
import signal
import threading
import time

import pytest

from rough_terrain_env import maneuvers


@pytest.mark.usefixtures("python_sigint")
def test_sigint_interrupts_a_long_batch() -> None:
    # About 100 s of runs on one worker; SIGINT arrives after 0.5 s.
    cases = [
        maneuvers.case("braking", {"speed": 4.0}, terrain=maneuvers.fractal(2.3, seed=s))
        for s in range(2000)
    ]
    sent: list[float] = []

    def interrupt() -> None:
        sent.append(time.monotonic())
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Timer(0.5, interrupt)
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            maneuvers.run_batch(cases, threads=1)
    finally:
        timer.cancel()
    assert sent, "the batch ended before the signal"
    assert time.monotonic() - sent[0] < 1.5
    # The extension still works afterwards.
    assert maneuvers.run_batch(cases[:1], threads=1)[0].stopped

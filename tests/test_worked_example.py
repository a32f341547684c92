"""docs/architecture.md's worked example: a specimen model of one's own, in one module, on every engine.

examples/pendulum_tmd.py defines a pendulum damper (its Python step and its declared compiled form)
and examples/pendulum_tmd.toml runs it through ``[specimen] model = "python"``. References: the
Python reference loop, which the compiled loop must equal to the bit; the linear oscillator of the
same physics (stiffness m g / L), whose one-step map the pendulum's must equal; and the offline
loop, which a real-time rehearsal of the file must equal to the bit up to its first missed deadline.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from stst.config import build, load_config
from stst.config.linearised import loop_matrix_of
from stst.control import spectral_radius
from stst.hybrid import HybridTest
from stst.kernels import FastPathNotice
from stst.realtime import generate_key, load_key
from stst.realtime.bench import ServerProcess
from stst.realtime.client import RealtimeClient
from stst.specimens import LinearOscillator
from stst.stability import loop_matrix

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "pendulum_tmd.toml"
GRAVITY = 9.80665


def _run(engine: str):
    test = build(load_config(EXAMPLE))
    hybrid = HybridTest(
        test.frame, test.specimen, test.table, test.controller, dt=test.hybrid.dt, engine=engine
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error", FastPathNotice)  # no fallback to the Python loop
        return hybrid.run(test.ground, duration=2.0)


def test_the_example_specimen_runs_on_the_compiled_loop_and_equals_the_python_loop_to_the_bit():
    compiled, python = _run("compiled"), _run("python")
    assert type(build(load_config(EXAMPLE)).specimen).__name__ == "PendulumTMD"
    assert compiled.summary["status"] == python.summary["status"] == "ok"
    for group in ("slow", "fast"):
        for signal in python[group].signals:
            np.testing.assert_array_equal(compiled[group][signal], python[group][signal], err_msg=signal)
    assert np.max(np.abs(python["fast"]["specimen_force"])) > 1.0  # the pendulum pushes the table


def test_the_example_specimen_is_in_the_stability_map_as_the_oscillator_it_is():
    # a pendulum of length L swinging little is an oscillator of stiffness m g / L on the table: the
    # two one-step maps are built from different classes' declared forms and must agree to round-off
    test = build(load_config(EXAMPLE))
    options = load_config(EXAMPLE)["specimen"]["options"]
    mass, length, damping = options["mass_kg"], options["length_m"], options["damping_n_s_m"]
    twin = LinearOscillator(mass, mass * GRAVITY / length, damping)
    phi = loop_matrix_of(test)
    reference = loop_matrix(test.frame, twin, 1, test.hybrid.dt, table=test.table, controller=test.controller)
    assert spectral_radius(phi) < 1.0
    assert np.max(np.abs(phi - reference)) <= 1e-12 * np.max(np.abs(reference))


@pytest.mark.filterwarnings("ignore::stst.specimens.ModelValidityWarning")
def test_the_example_specimen_rehearses_in_real_time_as_offline(tmp_path):
    # stst serve runs the example file's builder (in the file's folder: allowed without
    # --allow-builder-path); up to the first missed deadline the session is the offline loop's
    key_file = generate_key(tmp_path / "stst.key")
    test = build(load_config(EXAMPLE))
    with ServerProcess(EXAMPLE, key_file, options=["--watchdog-s", "10"]) as server:
        client = RealtimeClient(
            test, EXAMPLE.read_bytes(), load_key(key_file), server.url,
            grace_s=0.05, abort_after=10**6, hello_timeout_s=30.0, bye_timeout_s=30.0,
        )  # fmt: skip
        result = client.run()
    # the whole test ran, or a machine too busy for the server lost a TARGET from its full socket: the
    # documented reaction is then STEP_ORDER (tests/test_realtime.py checks that branch in detail)
    if result.summary["status"] != "ok":
        assert result.summary["trip"]["reason"] == "STEP_ORDER" and server.summary["counters"]["lost"] > 0
    offline = build(load_config(EXAMPLE))
    reference = offline.hybrid.run(offline.ground, duration=offline.duration)
    missed = result["timing"]["missed"] == 1.0
    k = int(np.argmax(missed)) + 1 if missed.any() else result["slow"].n_samples
    for name in reference["slow"].signals:
        assert np.array_equal(result["slow"][name][:k], reference["slow"][name][:k]), name

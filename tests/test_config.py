"""stst.config: the TOML test description, its validation, and that it builds what it says."""

from __future__ import annotations

import copy
import re
import tomllib
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse

from stst.config import build, config_from_dict, load_config, run_config
from stst.control import PAPER_PID_GAINS, TABLE1_GAINS, PIDController, TVCController
from stst.envelope import PAPER_TABLE_LIMITS
from stst.errors import ParameterError, StabilityError
from stst.hybrid import HybridTest
from stst.motions import integrate, synthetic_motion
from stst.reference import shaking_table_test, structure_with_tld
from stst.specimens import LinearTLD, ModelValidityWarning, RigidMass, paper_measurement_table, paper_tank
from stst.structure import paper_frame
from stst.table import paper_table

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

BASE = {
    "test": {"kind": "stst", "dt_s": 1 / 256, "fs_hz": 2048.0, "duration_s": 2.0, "seed": 3},
    "structure": {"preset": "paper-frame"},
    "specimen": {"model": "rigid-mass", "mass_kg": 20.0},
    "table": {"kind": "paper", "limits": {"payload_kg": 500.0}},
    "controller": {"kind": "tvc", "gains": "table1"},
    "motion": {"synthetic": True, "pga_m_s2": 0.35},
}


def with_changes(*changes, base=BASE):
    """A copy of ``base`` with ``("a.b.c", value)`` set (value ``None`` deletes the key)."""
    data = copy.deepcopy(base)
    for path, value in changes:
        *parents, last = path.split(".")
        node = data
        for key in parents:
            node = node.setdefault(key, {})
        if value is None:
            node.pop(last, None)
        else:
            node[last] = value
    return data


def ground_of(seed=3, pga=0.35, duration=2.0):
    return integrate(synthetic_motion(seed=seed, pga=pga, duration=duration, dt=0.01))


def assert_same_signals(a, b):
    assert set(a.groups) == set(b.groups)
    for name, group in a.groups.items():
        other = b.groups[name]
        assert set(group.signals) == set(other.signals)
        for key in group.signals:
            np.testing.assert_allclose(group[key], other[key], rtol=0, atol=1e-12, err_msg=f"{name}.{key}")


# ------------------------------------------------------------------------------ examples


def test_synthetic_example_parses_without_data_files():
    cfg = load_config(EXAMPLES / "ideal_table_synthetic.toml")
    assert cfg["table"]["kind"] == "ideal" and cfg["motion"]["synthetic"] is True
    assert cfg.source == str((EXAMPLES / "ideal_table_synthetic.toml").resolve())
    assert "controller" not in cfg.data


@pytest.mark.parametrize("name", ["paper_stst_tvc", "paper_stst_pid", "paper_stt_tvc"])
def test_paper_examples_parse(name, motions_dir, monkeypatch):
    monkeypatch.setenv("STST_MOTIONS", str(motions_dir))
    cfg = load_config(EXAMPLES / f"{name}.toml")
    assert Path(cfg["motion"]["file"]) == (motions_dir / "elcentro_1940_ns_peknold_dt002.AT2").resolve()
    assert cfg["test"]["kind"] == ("stt" if "stt" in name else "stst")
    assert cfg["controller"]["kind"] == ("pid" if "pid" in name else "tvc")


def test_realtime_rehearsal_example_is_the_benchmarks_paper_case():
    # the README's rehearsal runs the case `stst bench realtime` times (stst.realtime.bench.paper_config)
    from stst.realtime.bench import paper_config

    example = load_config(EXAMPLES / "realtime_rehearsal.toml").to_dict()
    expected = config_from_dict(tomllib.loads(paper_config(1 / 256, 60.0))).to_dict()
    assert example == expected
    assert example["test"]["dt_s"] == 1 / 256 and example["motion"]["synthetic"] is True


def test_every_example_is_covered():
    # the sweep files (`stst sweep`) are tested in tests/test_sweep*.py, the OpenSees one in tests/test_opensees_ns.py,
    # the pendulum damper (a specimen model of one's own) in tests/test_worked_example.py
    assert sorted(p.stem for p in EXAMPLES.glob("*.toml")) == [
        "ideal_table_synthetic",
        "opensees_steel01_frame",
        "paper_stst_pid",
        "paper_stst_tvc",
        "paper_stt_tvc",
        "pendulum_tmd",
        "realtime_rehearsal",
        "sweep_design_lead",
        "sweep_paper_gains",
    ]


@pytest.mark.filterwarnings("ignore::stst.specimens.ModelValidityWarning")
def test_paper_stst_example_runs_briefly(motions_dir, monkeypatch):
    monkeypatch.setenv("STST_MOTIONS", str(motions_dir))
    data = load_config(EXAMPLES / "paper_stst_tvc.toml").to_dict()
    data["test"]["duration_s"] = 1.0
    result = run_config(config_from_dict(data))
    assert result["fast"].n_samples == 2049
    assert 95.0 < result.summary["tracking_d_correlation_pct"] <= 100.0
    assert result.config["motion"]["pga_m_s2"] == 0.35


# ------------------------------------------------------------------------------ equals the hand-built test


@pytest.mark.filterwarnings("ignore::stst.specimens.ModelValidityWarning")
def test_stst_config_equals_hand_built_test():
    data = with_changes(
        (
            "specimen",
            {"model": "linear-tld", "units_on_table": 4, "force_scale": 6.0, "measurement_table": True},
        ),
    )
    result = run_config(config_from_dict(data))
    hand = HybridTest(
        paper_frame(),
        paper_measurement_table(LinearTLD(paper_tank())),
        paper_table(limits=replace(PAPER_TABLE_LIMITS, payload_kg=500.0)),
        TVCController(TABLE1_GAINS, fs=2048.0),
        dt=1 / 256,
    ).run(ground_of(), duration=2.0)
    assert_same_signals(result, hand)
    assert result.config["run"] == hand.config


def test_pid_config_equals_hand_built_test():
    data = with_changes(("controller", {"kind": "pid", "gains": "paper-pid"}), ("test.profile", "linear"))
    result = run_config(config_from_dict(data))
    hand = HybridTest(
        paper_frame(),
        RigidMass(20.0),
        paper_table(),
        PIDController(PAPER_PID_GAINS, fs=2048.0),
        dt=1 / 256,
        profile="linear",
    ).run(ground_of(), duration=2.0)
    assert_same_signals(result, hand)


def test_stt_config_equals_hand_built_test():
    data = with_changes(
        ("test", {"kind": "stt", "duration_s": 2.0, "seed": 3}),
        ("specimen", {"model": "linear-tld", "units_on_table": 24, "n_modes": 3}),
        ("motion.pga_m_s2", 0.7),
        ("table.limits.payload_kg", 5000.0),
    )
    result = run_config(config_from_dict(data))
    whole = structure_with_tld(paper_frame(), LinearTLD(paper_tank(), n_modes=3), 24)
    hand = shaking_table_test(
        whole, paper_table(), TVCController(TABLE1_GAINS, fs=2048.0), ground_of(pga=0.7), duration=2.0
    )
    assert_same_signals(result, hand)
    assert result.summary["kind"] == "stt" and result.summary["interface"] == "roof"


def test_result_config_is_complete_and_round_trips():
    import stst

    cfg = config_from_dict(BASE)
    result = run_config(cfg)
    assert result.config["stst_version"] == stst.__version__
    for section in ("test", "structure", "specimen", "table", "controller", "motion"):
        assert result.config[section] == cfg[section]
    assert result.config["test"]["profile"] == "quadratic"  # defaults are filled in
    assert config_from_dict(cfg.to_dict()).data == cfg.data
    assert result.summary["peak_interface_d_m"] > 0


def test_relative_record_path_resolves_against_the_toml_folder(tmp_path, monkeypatch):
    folder = tmp_path / "case"
    folder.mkdir()
    np.savetxt(folder / "rec.txt", 0.01 * np.sin(np.linspace(0, 20, 301)))
    (folder / "t.toml").write_text(
        """
[test]
dt_s = 0.00390625
[structure]
masses_kg = [1000.0, 1000.0]
stiffnesses_n_m = [1.0e6, 1.0e6]
damping = "modal"
[specimen]
model = "oscillator"
mass_kg = 10.0
stiffness_n_m = 4000.0
[table]
kind = "ideal"
[motion]
file = "rec.txt"
units = "g"
record_dt_s = 0.01
"""
    )
    monkeypatch.chdir(tmp_path)
    cfg = load_config(folder / "t.toml")
    assert cfg["motion"]["file"] == str((folder / "rec.txt").resolve())
    test = build(cfg)
    assert test.frame.n_dof == 2 and test.frame.labels[-1] == "floor 2"
    assert run_config(cfg)["slow"].n_samples == 769


def test_measurement_noise_is_seeded():
    data = with_changes(
        ("table", {"kind": "ideal"}),
        ("controller", None),
        ("test.duration_s", 0.5),
        (
            "specimen",
            {"model": "rigid-mass", "mass_kg": 5.0, "measurement_table": True, "force_noise_std_n": 1.0},
        ),
    )
    a = run_config(config_from_dict(data))["slow"]["interface_force"]
    b = run_config(config_from_dict(data))["slow"]["interface_force"]
    c = run_config(config_from_dict(with_changes(("test.seed", 4), base=data)))["slow"]["interface_force"]
    assert np.array_equal(a, b) and not np.array_equal(a, c)


# ------------------------------------------------------------------------------ bad configurations

SECTIONS_LIST = "'test', 'structure', 'specimen', 'table', 'controller', 'motion'"

BAD = {
    "unknown top-level key": (
        [("tset", {})],
        ParameterError,
        f"tset: expected a key of the top level (a section) (one of {SECTIONS_LIST}), got an unknown key "
        "(did you mean 'test'?)",
    ),
    "unknown nested key": (
        [("specimen.mas_kg", 2.0)],
        ParameterError,
        "specimen.mas_kg: expected a key of [specimen] for model 'rigid-mass' "
        "(one of 'model', 'units_on_table', 'mass_kg', 'force_scale', 'measurement_table'), got an unknown key "
        "(did you mean 'mass_kg'?)",
    ),
    "unknown gain": (
        [("controller.gains", {"kdf": 0.2, "kvff": 0.0})],
        ParameterError,
        "controller.gains.kvff: expected a key of [controller.gains] for kind 'tvc' "
        "(one of 'kdf', 'kvf', 'kaf', 'kdr', 'kvr', 'kar'), got an unknown key (did you mean 'kvf'?)",
    ),
    "wrong unit string": (
        [("motion", {"file": "RECORD", "units": "ft", "record_dt_s": 0.01})],
        ParameterError,
        "motion.units: expected one of 'g', 'm/s2', got 'ft'",
    ),
    "dt not a multiple of 1/fs": (
        [("test.dt_s", 0.003)],
        ParameterError,
        "test.dt_s: expected a whole multiple of 1/fs = 1/2048 s (e.g. 0.00292969 or 0.00341797 s), got 0.003",
    ),
    "dt above the CDM limit": (
        [("test.dt_s", 61 / 2048)],
        StabilityError,
        "test.dt_s: expected dt < 2/omega_max = 0.027851 s (omega_max = 71.81 rad/s), got 0.02978515625",
    ),
    "missing record file": (
        [("motion", {"file": "no_such_record.AT2"})],
        ParameterError,
        "motion.file: expected an existing record file (looked for ",
    ),
    "unset variable in the record path": (
        [("motion", {"file": "$STST_NO_SUCH_VARIABLE/x.AT2"})],
        ParameterError,
        "STST_NO_SUCH_VARIABLE not set), got '$STST_NO_SUCH_VARIABLE/x.AT2'",
    ),
    "specimen heavier than the payload": (
        [("specimen.mass_kg", 600.0)],
        ParameterError,
        "specimen: expected a specimen of at most 500 kg (table.limits.payload_kg), got 600 kg",
    ),
    "whole structure heavier than the payload": (
        [("test", {"kind": "stt"}), ("specimen", {"model": "linear-tld", "units_on_table": 24})],
        ParameterError,
        "structure: expected a whole structure (frame and tanks) of at most 500 kg (table.limits.payload_kg), got 1164.9",
    ),
    "string for dt_s": (
        [("test.dt_s", "0.0039")],
        ParameterError,
        "test.dt_s: expected a number > 0 [s], got '0.0039'",
    ),
    "negative mass": (
        [("specimen.mass_kg", -5.0)],
        ParameterError,
        "specimen.mass_kg: expected a number > 0 [kg], got -5.0",
    ),
    "negative storey mass": (
        [("structure", {"masses_kg": [100.0, -1.0], "stiffnesses_n_m": [1e5, 1e5]})],
        ParameterError,
        "structure.masses_kg[1]: expected a number > 0, got -1.0",
    ),
    "misspelt table kind": (
        [("table.kind", "papr")],
        ParameterError,
        "table.kind: expected one of 'paper', 'ideal', 'custom', got 'papr'",
    ),
    "unstable gains": (
        [("controller.gains", {"kdf": 5.0, "kvf": 0.0, "kaf": 0.0, "kdr": 5.0, "kvr": 0.0, "kar": 0.0})],
        StabilityError,
        "controller.gains: expected a stable closed loop (all discrete poles inside the unit circle; "
        "set controller.allow_unstable = true to run anyway), got largest |pole| = ",
    ),
    "gain preset of the other controller": (
        [("controller.gains", "paper-pid")],
        ParameterError,
        "controller.gains: expected one of 'table1' or an inline table of 'kdf', 'kvf', 'kaf', 'kdr', 'kvr', "
        "'kar' for kind 'tvc', got 'paper-pid'",
    ),
    "missing dt": (
        [("test.dt_s", None)],
        ParameterError,
        "test.dt_s: expected a number > 0 [s] (required), got nothing (the key is missing)",
    ),
    "missing section": (
        [("motion", None)],
        ParameterError,
        "motion: expected a [motion] table, got nothing (the key is missing)",
    ),
    "missing controller for a servo table": (
        [("controller", None)],
        ParameterError,
        "controller: expected a [controller] table for table.kind = 'paper', got nothing",
    ),
    "non-linear TLD in an STT": (
        [("test", {"kind": "stt"}), ("specimen", {"model": "nsd-tld", "amplitude_m": 0.002})],
        ParameterError,
        "specimen.model: expected 'linear-tld' for kind 'stt' (only linear TLDs join the whole structure",
    ),
    "dt_s in an STT": (
        [("test.kind", "stt"), ("specimen", {"model": "linear-tld"})],
        ParameterError,
        "test.dt_s: expected no 'dt_s' for kind 'stt'",
    ),
    "ideal table in an STT": (
        [("test", {"kind": "stt"}), ("specimen", {"model": "linear-tld"}), ("table.kind", "ideal")],
        ParameterError,
        "table.kind: expected 'paper' or 'custom' for kind 'stt'",
    ),
    "duration beyond the record": (
        [("motion", {"file": "RECORD", "units": "g", "record_dt_s": 0.01}), ("test.duration_s", 9.0)],
        ParameterError,
        "test.duration_s: expected at most the record's 3 s, got 9.0",
    ),
    "text record without units": (
        [("motion", {"file": "RECORD", "record_dt_s": 0.01})],
        ParameterError,
        "motion.units: expected 'g' or 'm/s2' for a text record, got nothing",
    ),
    "fs too slow for the plant": (
        [("test.fs_hz", 128.0), ("test.dt_s", 1 / 128)],
        ParameterError,
        "test.fs_hz: expected a rate >= 10 samples per period of omega0",
    ),
    "integer where a boolean is needed": (
        [("specimen.measurement_table", 1)],
        ParameterError,
        "specimen.measurement_table: expected true or false, got 1",
    ),
    "custom table without its plant": (
        [("table", {"kind": "custom", "kv_mm_s_v": 34.0, "omega0_rad_s": 100.0})],
        ParameterError,
        "table.xi0: expected a number in (0, 1] (required), got nothing",
    ),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_configuration_is_refused_before_anything_runs(case, tmp_path, monkeypatch):
    changes, error, message = BAD[case]
    record = tmp_path / "record.txt"
    np.savetxt(record, 0.1 * np.sin(np.linspace(0, 10, 301)))
    changes = [
        (k, {**v, "file": str(record)} if isinstance(v, dict) and v.get("file") == "RECORD" else v)
        for k, v in changes
    ]

    def ran(*args, **kwargs):
        raise AssertionError("the test ran")

    monkeypatch.setattr(HybridTest, "run", ran)
    monkeypatch.setattr("stst.reference.shaking_table_test", ran)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(error) as info:
        config_from_dict(with_changes(*changes))
    assert message in str(info.value), str(info.value)


def test_error_names_a_toml_syntax_error(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("[test\ndt_s = 1\n")
    with pytest.raises(ParameterError, match=re.escape(f"{path}: expected a valid TOML file")):
        load_config(path)
    with pytest.raises(FileNotFoundError):
        load_config(tmp_path / "absent.toml")


def test_a_model_validity_warning_is_not_an_error():
    data = with_changes(("test.duration_s", 0.25), ("specimen", {"model": "nsd-tld", "amplitude_m": 0.002}))
    with pytest.warns(ModelValidityWarning):
        cfg = config_from_dict(data)
    assert cfg["specimen"]["mass_model"] == "water"


def test_allow_unstable_skips_the_stability_check():
    gains = {"kdf": 5.0, "kvf": 0.0, "kaf": 0.0, "kdr": 5.0, "kvr": 0.0, "kar": 0.0}
    cfg = config_from_dict(with_changes(("controller.gains", gains), ("controller.allow_unstable", True)))
    assert cfg["controller"]["gains"] == gains


def test_pid_with_velocity_feedforward_preset_and_inline():
    # The preset is stst.control.PAPER_PID_VFF_GAINS; an inline kvff reaches the controller.
    from stst.config import build, config_from_dict
    from stst.control import PAPER_PID_VFF_GAINS

    base = {
        "test": {"kind": "stst", "dt_s": 1 / 256, "duration_s": 0.5},
        "structure": {"preset": "paper-frame"},
        "specimen": {"model": "rigid-mass", "mass_kg": 10.0},
        "table": {"kind": "paper"},
        "motion": {"synthetic": True},
    }
    preset = build(config_from_dict({**base, "controller": {"kind": "pid", "gains": "paper-pid-vff"}}))
    assert preset.controller.gains == PAPER_PID_VFF_GAINS
    inline = build(
        config_from_dict({**base, "controller": {"kind": "pid", "gains": {"kp": 0.5, "kvff": 0.02}}})
    )
    assert inline.controller.gains.kvff == 0.02


def test_table_limits_default_to_the_paper_preset_and_can_be_changed_or_switched_off():
    # the preset itself, key by key overridable, or no interlock at all
    assert build(config_from_dict(with_changes(("table.limits", None)))).table.limits == PAPER_TABLE_LIMITS
    changed = build(config_from_dict(with_changes(("table.limits", {"stroke_m": 0.1})))).table.limits
    assert changed == replace(PAPER_TABLE_LIMITS, stroke_m=0.1)
    assert build(config_from_dict(with_changes(("table.limits", {"enabled": False})))).table.limits is None
    ideal = with_changes(("table", {"kind": "ideal", "limits": {"stroke_m": 0.1}}))
    assert build(config_from_dict(ideal)).table.limits.to_dict()["stroke_m"] == 0.1
    assert build(config_from_dict(with_changes(("table", {"kind": "ideal"})))).table.limits is None


@pytest.mark.parametrize(
    "limits, message",
    [
        (
            {"enabled": False, "stroke_m": 0.1},
            "table.limits.stroke_m: expected no 'stroke_m' with enabled = false",
        ),
        ({"stroke": 0.1}, "table.limits.stroke: expected a key of [table.limits]"),
        ({"valve_v": 0.0}, "table.limits.valve_v: expected a number > 0 [V], got 0.0"),
        (
            {"ramp_deceleration_m_s2": 20.0},
            "table.limits.ramp_deceleration_m_s2: expected at most the acceleration",
        ),
    ],
)
def test_bad_table_limits_are_refused(limits, message):
    with pytest.raises(ParameterError, match=re.escape(message)):
        build(config_from_dict(with_changes(("table.limits", limits))))


def test_an_aborted_run_says_so_in_its_summary_and_quotes_no_tracking():
    # an 8 mm stroke: the ground's peak (5.8 mm) is inside it, so the test starts; the interface's
    # absolute motion (11 mm) is not, and the step whose commands would leave it is refused before
    # any is given
    data = with_changes(("table.limits", {"stroke_m": 0.008}), ("motion.pga_m_s2", 1.0))
    summary = run_config(config_from_dict(data)).summary
    assert summary["status"] == "aborted" and summary["abort"]["limit"] == "target_out_of_range"
    assert summary["abort"]["quantity"] == "displacement" and abs(summary["abort"]["value"]) > 0.008
    assert summary["tracking_d_correlation_pct"] is None and summary["peak_table_displacement_m"] > 0.0


def test_compensation_keys_reach_the_hybrid_test_and_bad_ones_are_named(tmp_path):
    # [test] compensation / [test.compensation_options] build the block of stst.compensation in the
    # HybridTest's command stream; bad options name their dotted key, lead_s > 0 with a block is refused
    data = load_config(EXAMPLES / "ideal_table_synthetic.toml").to_dict()
    data["test"].update(compensation="polynomial", compensation_options={"delay": 0.004, "order": 3})
    hybrid = build(config_from_dict(data)).hybrid
    assert hybrid.compensation_config == {"name": "polynomial", "options": {"delay": 0.004, "order": 3}}
    for change, key in (
        ({"compensation_options": {"delay": 0.004, "bogus": 1}}, "test.compensation_options"),
        ({"compensation": "smith"}, "test.compensation"),
        ({"lead_s": 0.01}, "test.lead_s"),
    ):
        bad = {**data, "test": {**data["test"], **change}}
        with pytest.raises(ParameterError) as err:
            config_from_dict(bad)
        assert err.value.name.startswith(key)


def _opensees_config(builder: str) -> dict:
    return {
        "test": {"dt_s": 1 / 2048, "duration_s": 0.1},
        "structure": {"kind": "opensees", "builder": builder, "interface_node": 3, "dof": 1},
        "specimen": {"model": "rigid-mass", "mass_kg": 5.0},
        "table": {"kind": "ideal"},
        "motion": {"synthetic": True},
    }


def test_a_builder_outside_the_configs_folder_is_refused_unless_allowed(tmp_path):
    # The builder is Python that runs when the configuration loads: by default only a file in the
    # configuration's folder (or below it) may run; the refusal comes before anything is imported
    folder, elsewhere = tmp_path / "config", tmp_path / "elsewhere"
    (folder / "models").mkdir(parents=True)
    elsewhere.mkdir()
    for place in (folder / "models", elsewhere):
        (place / "frame.py").write_text("def build(ops):\n    raise AssertionError('must not run')\n")
    outside = str(elsewhere / "frame.py") + ":build"
    with pytest.raises(
        ParameterError, match=r"structure\.builder: expected a Python file in the configuration's"
    ):
        config_from_dict(_opensees_config(outside), folder, check_build=False)
    with pytest.raises(ParameterError, match="--allow-builder-path"):
        config_from_dict(_opensees_config("../elsewhere/frame.py:build"), folder, check_build=False)
    inside = config_from_dict(_opensees_config("models/frame.py:build"), folder, check_build=False)
    assert inside["structure"]["builder"] == f"{folder / 'models' / 'frame.py'}:build"
    allowed = config_from_dict(_opensees_config(outside), folder, check_build=False, allow_builder_path=True)
    assert allowed["structure"]["builder"] == outside


def test_the_cli_refuses_a_builder_outside_the_configs_folder(tmp_path):
    import json

    from typer.testing import CliRunner

    from stst.cli import app

    (tmp_path / "config").mkdir()
    (tmp_path / "frame.py").write_text("def build(ops):\n    raise AssertionError('must not run')\n")
    path = tmp_path / "config" / "t.toml"
    config = _opensees_config("../frame.py:build")
    lines = []
    for section, values in config.items():
        lines.append(f"[{section}]")
        lines += [f"{key} = {json.dumps(value)}" for key, value in values.items()]
    path.write_text("\n".join(lines) + "\n")
    out = CliRunner().invoke(app, ["run", str(path), "--out", str(tmp_path / "out")])
    assert out.exit_code == 2 and out.output.startswith("error: structure.builder: expected a Python file")
    assert "--allow-builder-path" in out.output and not (tmp_path / "out").exists()


def test_a_sparse_shear_frame_runs_as_its_dense_twin():
    # structure.sparse = true assembles scipy.sparse M, C, K (shear_frame(sparse=True)). Reference: the
    # same frame dense. The two differ only by round-off: Rayleigh damping from the two lowest modes by
    # shift-invert Lanczos instead of a dense eigensolver (frequencies equal to ~1e-12) and a sparse LU of
    # the CDM's A = M/dt² + C/(2 dt) (diagonally dominant, condition number near 1) instead of a dense
    # one; over 2048 steps of a stable map that stays far below 1e-10 of the peak (4e-12 measured)
    def run(sparse):
        config = {
            "test": {"dt_s": 1 / 1024, "duration_s": 2.0},
            "structure": {"masses_kg": [2000.0] * 20, "stiffnesses_n_m": [2e7] * 20, "sparse": sparse},
            "specimen": {"model": "linear-tld", "units_on_table": 4, "force_scale": 6.0},
            "table": {"kind": "ideal"},
            "motion": {"synthetic": True},
        }
        test = build(config_from_dict(config))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the notice that the Python loop runs a sparse frame
            return test, test.run()

    sparse_test, sparse = run(True)
    dense_test, dense = run(False)
    assert scipy.sparse.issparse(sparse_test.frame.K) and not scipy.sparse.issparse(dense_test.frame.K)
    for name in ("d_floor_20", "a_floor_1", "interface_force"):
        x, y = sparse["slow"][name], dense["slow"][name]
        assert np.max(np.abs(x - y)) <= 1e-10 * np.max(np.abs(y)), name


def _python_specimen_config(builder, options=None):
    return {
        "test": {"dt_s": 1 / 256, "duration_s": 0.5},
        "structure": {"preset": "paper-frame"},
        "specimen": {"model": "python", "builder": builder, "options": options or {}},
        "table": {"kind": "ideal"},
        "motion": {"synthetic": True},
    }


def test_a_python_specimen_model_is_built_from_its_builder_with_its_options(tmp_path):
    (tmp_path / "mine.py").write_text(
        "from stst.specimens import RigidMass\n"
        "def heavy(mass_kg):\n    return RigidMass(mass_kg)\n"
        "def not_a_specimen():\n    return 3.0\n"
        "def broken(mass_kg):\n    raise RuntimeError('no such mass')\n"
    )
    test = build(config_from_dict(_python_specimen_config("mine.py:heavy", {"mass_kg": 12.5}), tmp_path))
    assert type(test.specimen).__name__ == "RigidMass" and test.specimen.mass == 12.5
    with pytest.raises(
        ParameterError,
        match=r"^specimen\.builder: expected a function returning a stst\.specimens\.Specimen, got float",
    ):
        build(config_from_dict(_python_specimen_config("mine.py:not_a_specimen"), tmp_path))
    with pytest.raises(
        ParameterError,
        match=r"^specimen\.builder: expected a builder that makes its specimen, got RuntimeError: no such mass",
    ):
        build(config_from_dict(_python_specimen_config("mine.py:broken", {"mass_kg": 1.0}), tmp_path))
    with pytest.raises(ParameterError, match=r"^specimen\.builder: expected a function 'absent' in mine\.py"):
        build(config_from_dict(_python_specimen_config("mine.py:absent"), tmp_path))
    with pytest.raises(
        ParameterError, match=r"^specimen\.options: expected a table of the builder's keyword arguments"
    ):
        config_from_dict(_python_specimen_config("mine.py:heavy", {"not an identifier": 1}), tmp_path)


def test_a_python_specimen_builder_outside_the_configs_folder_is_refused_unless_allowed(tmp_path):
    # the builder is code that runs when the configuration loads: the structure builder's rule holds
    folder, outside = tmp_path / "configs", tmp_path / "elsewhere"
    folder.mkdir()
    outside.mkdir()
    (outside / "mine.py").write_text(
        "from stst.specimens import RigidMass\ndef heavy():\n    return RigidMass(3.0)\n"
    )
    config = _python_specimen_config(str(outside / "mine.py") + ":heavy")
    with pytest.raises(
        ParameterError, match=r"^specimen\.builder: expected a Python file in the configuration's folder"
    ):
        config_from_dict(config, folder)
    assert build(config_from_dict(config, folder, allow_builder_path=True)).specimen.mass == 3.0


@pytest.mark.parametrize(
    ("section", "key", "value", "message"),
    [
        (
            "limits",
            "stroke_m",
            250.0,
            r"at most 2 m .*was it typed in millimetres\? 250 millimetres = 0\.25 m\), got 250 m",
        ),
        (
            "limits",
            "velocity_m_s",
            600.0,
            r"at most 5 m/s .*was it typed in mm/s\? 600 mm/s = 0\.6 m/s\), got 600 m/s",
        ),
        ("limits", "acceleration_m_s2", 15000.0, r"at most 500 m/s² .*mm/s²"),
        ("limits", "valve_v", 10000.0, r"at most 100 V .*millivolts\? 10000 millivolts = 10 V"),
        ("table", "stroke_limit_m", 250.0, r"at most 2 m .*millimetres"),
    ],
)
def test_a_value_no_shaking_table_has_is_refused_with_the_unit_it_looks_typed_in(
    section, key, value, message
):
    table = (
        {"kind": "paper", "limits": {key: value}} if section == "limits" else {"kind": "paper", key: value}
    )
    name = f"table.limits.{key}" if section == "limits" else f"table.{key}"
    data = {
        "test": {"dt_s": 1 / 256, "duration_s": 1.0},
        "structure": {"preset": "paper-frame"},
        "specimen": {"model": "rigid-mass", "mass_kg": 5.0},
        "table": table,
        "controller": {"kind": "tvc"},
        "motion": {"synthetic": True},
    }
    with pytest.raises(ParameterError, match=rf"^{re.escape(name)}: expected {message}"):
        config_from_dict(data)


@pytest.mark.parametrize("kind", ["stst", "stt"])
def test_a_ground_motion_beyond_the_envelope_is_refused_before_the_run(kind):
    # the synthetic motion scaled to 35 m/s², against the paper envelope's 15 m/s²: refused at build,
    # naming the limit and the unit, before any sample is commanded
    data = {
        "test": {"kind": kind, "duration_s": 5.0} | ({"dt_s": 1 / 256} if kind == "stst" else {}),
        "structure": {"preset": "paper-frame"},
        "specimen": {"model": "linear-tld", "units_on_table": 24 if kind == "stt" else 4},
        "table": {"kind": "paper"},
        "controller": {"kind": "tvc"},
        "motion": {"synthetic": True, "pga_m_s2": 35.0},
    }
    with pytest.raises(
        ParameterError,
        match=r"^motion: expected .*its peak acceleration 3\d\.\d m/s² is beyond table\.limits\.acceleration_m_s2 = 15 m/s²",
    ):
        build(config_from_dict(data))


def test_the_cli_refuses_a_stroke_in_millimetres_in_one_line(tmp_path):
    from typer.testing import CliRunner

    from stst.cli import app

    config = tmp_path / "mm.toml"
    config.write_text(
        '[test]\ndt_s = 0.00390625\nduration_s = 1.0\n[structure]\npreset = "paper-frame"\n'
        '[specimen]\nmodel = "rigid-mass"\nmass_kg = 5.0\n[table]\nkind = "paper"\n'
        '[table.limits]\nstroke_m = 250\n[controller]\nkind = "tvc"\n[motion]\nsynthetic = true\n'
    )
    out = CliRunner().invoke(app, ["run", str(config), "--out", str(tmp_path / "out")])
    lines = [line for line in out.output.splitlines() if line.strip()]
    assert out.exit_code == 2 and len(lines) == 1
    assert (
        lines[0].startswith("error: table.limits.stroke_m: expected at most 2 m")
        and "millimetres" in lines[0]
    )

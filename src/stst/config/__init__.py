"""A TOML description of one test: schema, validation, and the objects it builds.

One file describes one test: a shaking table substructure test (``kind =
"stst"``, :class:`~stst.hybrid.HybridTest`) or a conventional shaking table
test of the whole structure (``kind = "stt"``,
:func:`~stst.reference.shaking_table_test`). :func:`load_config` parses and
validates the file *and* builds every object once, so every mistake is refused
before anything runs, with a :class:`~stst.errors.ParameterError` that names
the key by its dotted path, what was expected and what was given::

    table.kind: expected one of 'paper', 'ideal', 'custom', got 'papr'

Unknown keys are refused everywhere (the message lists the allowed ones), keys
that do not apply to the chosen variant too (``test.dt_s`` in an STT, a
``mass_kg`` for a TLD). Every dimensional key carries its unit in its name
(``dt_s``, ``fs_hz``, ``mass_kg`` …); the controller gains are in the paper's
laboratory units (V/mm, V/(mm/s), V/(mm/s²), Table 1), as in
:class:`~stst.control.TVCGains` and :class:`~stst.control.PIDGains`.

Schema (``docs/config.md`` lists every key with its type, unit and default)::

    [test]
    kind = "stst"            # "stst" (hybrid, default) or "stt" (whole structure on the table)
    dt_s = 0.00048828125     # integration step, stst only, a whole multiple of 1/fs, below the CDM limit
    fs_hz = 2048.0           # controller rate (default 2048)
    duration_s = 20.0        # optional: the record's length by default (30 s for a synthetic motion)
    seed = 0                 # synthetic motion and measurement noise (default 0)
    profile = "quadratic"    # stst only: "quadratic" (explicit targets), "cubic", "linear", "hold"
    latency_samples = 0      # stst only
    lead_s = 0.0             # stst only

    [structure]              # either a preset ...
    preset = "paper-frame"
    # ... or a shear frame: masses_kg = [...], stiffnesses_n_m = [...],
    # damping = "rayleigh" | "modal" | "none", damping_ratio = 0.02, interface_dof = n - 1

    [specimen]
    model = "linear-tld"     # "linear-tld", "shallow-water-tld", "nsd-tld", "rigid-mass", "oscillator"
    units_on_table = 4       # identical units on the table (Replicated); tanks of the structure in an STT
    force_scale = 6.0        # stst only: measured force multiplied before feedback (Scaled)
    measurement_table = true # stst only: wrap in ForceMeasurementTable (Eq. 19)
    # TLD models: [specimen.tank] length_m, width_m, depth_m (the paper's tank by default)
    # linear-tld: n_modes, damping_ratio, surface_factor, amplitude_damping
    # shallow-water-tld: n_cells, surface_factor, substeps
    # nsd-tld: amplitude_m, mass_model
    # rigid-mass: mass_kg; oscillator: mass_kg, stiffness_n_m, damping_n_s_m, attachment
    # measurement table: top_mass_kg, unit_shell_mass_kg, top_mass_estimate_kg,
    #   subtract_shells, accel_noise_std_m_s2, force_noise_std_n

    [table]
    kind = "paper"           # "paper" (calibrated plant), "ideal" (stst only), "custom"
    # custom: kv_mm_s_v, omega0_rad_s, xi0
    # paper / custom: valve_time_constant_s, delay_samples, command_limit_v,
    #   command_resolution_v, velocity_limit_m_s, stroke_limit_m, table_mass_kg
    # ideal: derivatives = "commanded" | "differenced"

    [table.limits]           # the interlock's envelope: the paper table's by default, none for the others
    enabled = true           # false: no interlock (the run goes on whatever the table does)
    stroke_m = 0.25          # each key overrides the preset: stroke_m, velocity_m_s, acceleration_m_s2,
    payload_kg = 10000.0     #   valve_v, payload_kg (a heavier specimen / whole structure is refused),
                             #   ramp_deceleration_m_s2, settle_s (the ramp to rest after a trip)

    [controller]             # required for a paper / custom table; validated but unused by an ideal one
    kind = "tvc"             # "tvc" or "pid"
    gains = "table1"         # "table1" (tvc), "paper-pid" / "paper-pid-vff" (pid), or an inline table
                             # {kdf, kvf, kaf, kdr, kvr, kar} / {kp, ki, kd, derivative_filter_s, kvff}
    allow_unstable = false   # skip the closed-loop stability check

    [motion]                 # either a record ...
    file = "$STST_MOTIONS/elcentro_1940_ns_peknold_dt002.AT2"  # env vars and ~ expanded;
                             # relative paths resolve against the TOML file's folder
    units = "g"              # "g" or "m/s2": optional for AT2 (header), required for text
    record_dt_s = 0.01       # one-column text only
    pga_m_s2 = 0.35          # optional scaling
    baseline = "polynomial"  # or "none" (see stst.motions.integrate)
    # ... or synthetic = true (seeded by test.seed; record_dt_s default 0.01, pga_m_s2 default 0.35)

Checks before a run: types, signs and choices of every key; Δt a whole
multiple of 1/fs (:func:`~stst.profiles.samples_per_step`) and below the CDM
limit 2/ω_max (:class:`~stst.errors.StabilityError` from
:class:`~stst.integrators.CentralDifference`, both numbers named); the record
file exists; the duration fits the record; the specimen (the whole structure in
an STT) is not heavier than ``table.limits.payload_kg``; the controller gains give a
stable sampled loop (:func:`~stst.control.check_closed_loop_stability`).

Examples
--------
>>> cfg = config_from_dict({
...     "test": {"dt_s": 1 / 256, "duration_s": 1.0},
...     "structure": {"preset": "paper-frame"},
...     "specimen": {"model": "rigid-mass", "mass_kg": 10.0},
...     "table": {"kind": "ideal"},
...     "motion": {"synthetic": True},
... })
>>> cfg["test"]["fs_hz"], cfg["table"]["kind"]
(2048.0, 'ideal')
>>> result = run_config(cfg)
>>> result["slow"].n_samples, result.config["stst_version"] == __import__("stst").__version__
(257, True)
>>> config_from_dict({"test": {"dt_s": 1 / 256}, "structure": {"preset": "paper-frame"},
...     "specimen": {"model": "rigid-mass", "mass_kg": 10.0},
...     "table": {"kind": "papr"}, "motion": {"synthetic": True}})
Traceback (most recent call last):
...
stst.errors.ParameterError: table.kind: expected one of 'paper', 'ideal', 'custom', got 'papr'
"""

from stst.config.build import ConfiguredTest, build, run_config
from stst.config.load import config_from_dict, load_config
from stst.config.schema import CONTROLLER_KINDS, SPECIMEN_MODELS, TABLE_KINDS, TEST_KINDS, TestConfig

__all__ = [
    "TEST_KINDS",
    "SPECIMEN_MODELS",
    "TABLE_KINDS",
    "CONTROLLER_KINDS",
    "TestConfig",
    "ConfiguredTest",
    "load_config",
    "config_from_dict",
    "build",
    "run_config",
]

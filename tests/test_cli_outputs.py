"""Output paths are checked before anything runs: a file, a file as parent, a read-only folder.

"Before anything runs" is checked by what happened, never by how long it took: the function
that would start the run is replaced by a tripwire (in this process with monkeypatch, in a
fresh process by :data:`FRESH_CLI`, which leaves a marker file when tripped), and the command
must exit 2 with its one ``error:`` line, no progress line and nothing written.
"""

from __future__ import annotations

import errno
import os
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

import stst.cli._app as cli_app
from stst.cli import app
from stst.cli._app import check_output_file, check_output_folder
from stst.errors import ParameterError

runner = CliRunner()
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _must_not_run(*args, **kwargs):
    raise AssertionError("the run started although its output cannot be written")


def _read_only(folder):
    raise OSError(errno.EROFS, "Read-only file system", str(folder))


def _error_lines(result) -> list[str]:
    return [line for line in result.stderr.splitlines() if line.strip()]


FRESH_CLI = """
import sys
from pathlib import Path

import {module} as target


def tripwire(*args, **kwargs):
    Path({marker!r}).write_text("the run started")
    raise SystemExit(3)


target.{name} = tripwire
from stst.cli import main

main()
"""
"""A fresh ``stst`` process whose ``{module}.{name}`` (what starts the run) leaves ``{marker}`` if called."""

HANG_GUARD_S = 120
"""subprocess ``timeout=`` of the fresh-process tests: bounds the wait; not a verdict."""


def _fresh_cli(args, module: str, name: str, marker: Path, **env: str) -> subprocess.CompletedProcess:
    """Run ``stst ARGS`` in a fresh interpreter with the tripwire on ``module.name`` (and ``env`` set)."""
    code = FRESH_CLI.format(module=module, name=name, marker=str(marker))
    return subprocess.run(
        [sys.executable, "-c", code, *args],
        capture_output=True,
        text=True,
        timeout=HANG_GUARD_S,  # bounds the wait; not a verdict
        check=False,
        env={**os.environ, "COLUMNS": "200", **env},
    )


def test_run_out_an_existing_file_is_refused_before_the_run_in_a_fresh_process(tmp_path):
    # Reference: a tripwire on stst.config.build, which builds the test `stst run` would run; the
    # refusal must come first: exit 2, the one error line and no progress line, the file untouched.
    target = tmp_path / "results"
    target.write_text("not a folder")
    marker = tmp_path / "started"
    args = ["run", str(EXAMPLES / "paper_stst_tvc.toml"), "--out", str(target)]
    proc = _fresh_cli(args, "stst.config", "build", marker)
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert lines == [f"error: out: expected a writable folder, got '{target}' (is a file)"]
    assert proc.stdout == ""
    assert not marker.exists()
    assert target.read_text() == "not a folder"
    assert sorted(tmp_path.iterdir()) == [target]  # nothing written beside it


@pytest.mark.parametrize(
    ("command", "module", "name"),
    [
        (["run", str(EXAMPLES / "paper_stst_tvc.toml")], "stst.config", "build"),
        (["paper"], "stst.experiments.paper", "run_paper"),
    ],
    ids=["run", "paper"],
)
def test_the_fresh_process_tripwire_catches_a_run(tmp_path, motions_dir, command, module, name):
    # The tripwires can fail: with a writable --out the run starts, the marker appears, exit 3.
    marker = tmp_path / "started"
    args = [*command, "--out", str(tmp_path / "out")]
    proc = _fresh_cli(args, module, name, marker, STST_MOTIONS=str(motions_dir))
    assert proc.returncode == 3, proc.stderr
    assert marker.read_text() == "the run started"


def test_run_out_an_existing_file_starts_no_simulation(tmp_path, monkeypatch):
    import stst.config

    monkeypatch.setattr(stst.config, "build", _must_not_run)
    target = tmp_path / "file.h5"
    target.write_text("x")
    result = runner.invoke(app, ["run", str(EXAMPLES / "paper_stst_tvc.toml"), "--out", str(target)])
    assert result.exit_code == 2
    assert _error_lines(result) == [f"error: out: expected a writable folder, got '{target}' (is a file)"]


def test_run_out_below_a_file_is_refused(tmp_path):
    parent = tmp_path / "file"
    parent.write_text("x")
    result = runner.invoke(app, ["run", str(EXAMPLES / "paper_stst_tvc.toml"), "--out", str(parent / "sub")])
    assert result.exit_code == 2
    (line,) = _error_lines(result)
    assert line.startswith("error: out: expected a writable folder") and "is a file" in line


def test_paper_out_on_a_read_only_file_system_starts_no_simulation(tmp_path, monkeypatch):
    import stst.experiments.paper

    monkeypatch.setattr(stst.experiments.paper, "run_paper", _must_not_run)
    monkeypatch.setattr(cli_app, "_probe", _read_only)
    result = runner.invoke(app, ["paper", "--out", str(tmp_path / "new"), "--duration", "1"])
    assert result.exit_code == 2
    (line,) = _error_lines(result)
    assert line.startswith(f"error: out: expected a writable folder, got '{tmp_path / 'new'}'")
    assert "read-only file system" in line
    assert not (tmp_path / "new").exists()


def test_paper_out_an_existing_file_starts_no_simulation(tmp_path, monkeypatch):
    import stst.experiments.paper

    monkeypatch.setattr(stst.experiments.paper, "run_paper", _must_not_run)
    target = tmp_path / "report"
    target.write_text("x")
    result = runner.invoke(app, ["paper", "--out", str(target)])
    assert result.exit_code == 2
    assert _error_lines(result) == [f"error: out: expected a writable folder, got '{target}' (is a file)"]


def test_stability_png_checked_before_the_map(tmp_path, monkeypatch):
    import stst.stability

    monkeypatch.setattr(stst.stability, "stability_map", _must_not_run)
    result = runner.invoke(app, ["stability", "--png", str(tmp_path)])
    assert result.exit_code == 2
    assert _error_lines(result) == [
        f"error: png: expected a writable file path, got '{tmp_path}' (is a folder)"
    ]
    monkeypatch.setattr(cli_app, "_probe", _read_only)
    result = runner.invoke(app, ["stability", "--png", str(tmp_path / "map.png")])
    assert result.exit_code == 2
    (line,) = _error_lines(result)
    assert line.startswith("error: png: expected a writable file path") and "read-only file system" in line


@pytest.mark.parametrize(
    ("code", "why"), [(errno.EROFS, "read-only file system"), (errno.EACCES, "permission denied")]
)
def test_probe_errors_are_named(tmp_path, monkeypatch, code, why):
    def probe(folder):
        raise OSError(code, os.strerror(code), str(folder))

    monkeypatch.setattr(cli_app, "_probe", probe)
    with pytest.raises(ParameterError, match=why) as err:
        check_output_folder("out", tmp_path)
    assert str(err.value).startswith(f"out: expected a writable folder, got '{tmp_path}'")
    with pytest.raises(ParameterError, match=why):
        check_output_file("png", tmp_path / "a" / "b.png")


def test_the_probe_is_made_in_the_nearest_existing_folder_and_removed(tmp_path, monkeypatch):
    seen = []
    real = cli_app._probe
    monkeypatch.setattr(cli_app, "_probe", lambda folder: (seen.append(folder), real(folder)))
    assert check_output_folder("out", tmp_path / "a" / "b") == tmp_path / "a" / "b"
    assert check_output_file("png", tmp_path / "c" / "map.png") == tmp_path / "c" / "map.png"
    assert seen == [tmp_path, tmp_path]
    assert list(tmp_path.iterdir()) == []  # nothing created, probe removed
    existing = tmp_path / "old.png"
    existing.write_text("x")
    assert check_output_file("png", existing) == existing and existing.read_text() == "x"


@pytest.fixture
def read_only_mount(tmp_path):
    """A real read-only file system (a tmpfs mounted ro); skipped where mounting is not allowed."""
    folder = tmp_path / "ro"
    folder.mkdir()
    mounted = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", str(folder)], capture_output=True, check=False
    )
    if mounted.returncode != 0:
        pytest.skip("cannot mount a read-only tmpfs here (needs root): " + mounted.stderr.decode().strip())
    yield folder
    subprocess.run(["umount", str(folder)], check=False)


def test_paper_out_on_a_real_read_only_file_system_is_refused_before_the_run(read_only_mount, tmp_path):
    # Reference: a tripwire on stst.experiments.paper.run_paper in a fresh process; the refusal
    # must come first: exit 2, the one error line (no stage's progress line), nothing run.
    marker = tmp_path / "started"
    result = _fresh_cli(
        ["paper", "--out", str(read_only_mount / "x")], "stst.experiments.paper", "run_paper", marker
    )
    assert result.returncode == 2, result.stderr
    assert result.stderr.splitlines() == [
        f"error: out: expected a writable folder, got '{read_only_mount / 'x'}' "
        f"(read-only file system in '{read_only_mount}')"
    ]
    assert result.stdout == "" and not marker.exists()

"""The table server obeys no TARGET that would make the table jump: the continuity check of the command path.

References: the envelope's promise that between two samples the commanded displacement moves by at
most one sample's travel at the velocity limit, v_max/fs (stst.envelope), now from step 0 on, for
targets as for the interlock's ramp; the offline loop (HybridTest, engine "python"), which runs the
same check (TableLimits.check_commands) and must refuse the same step with the same value.

Each test serves one session on a thread (stst.realtime.server.TableServer) and plays the client
by hand with the protocol's Sender, so that it can send what no honest client would: an
authenticated TARGET of d = 0.2 m (inside the 0.25 m stroke) with v = a = 0, at rest.
"""

from __future__ import annotations

import hashlib
import hmac
import math
import socket
import struct
import threading
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stst.config import build, config_from_dict, load_config
from stst.hybrid import HybridTest
from stst.integrators import StepTargets
from stst.realtime import (
    FROM_CLIENT,
    FROM_SERVER,
    PAYLOADS,
    PROTOCOL_VERSION,
    REJECTIONS,
    Kind,
    Receiver,
    Sender,
    config_digest,
    generate_key,
    load_key,
    profile_code,
)
from stst.realtime.bench import ServerProcess, paper_config
from stst.realtime.client import RealtimeClient
from stst.realtime.codes import MAGIC, TripReason, WelcomeStatus
from stst.realtime.protocol import target_fields
from stst.realtime.runlog import read_log
from stst.realtime.server import TableServer

pytestmark = pytest.mark.filterwarnings("ignore::stst.specimens.ModelValidityWarning")

KEY = bytes(range(32))
FS, DT = 2048.0, 1 / 256
V_MAX = 0.6  # the paper envelope's velocity limit [m/s]
STEP_BOUND = V_MAX / FS
CONFIG = {
    "test": {"dt_s": DT, "duration_s": 0.5},
    "structure": {"preset": "paper-frame"},
    "specimen": {"model": "rigid-mass", "mass_kg": 5.0},
    "table": {"kind": "paper"},
    "controller": {"kind": "tvc"},
    "motion": {"synthetic": True},
}
CONFIG_BYTES = b"the session's configuration"
WAIT_S = 30.0  # bounds every wait on a datagram or the server's thread; not a verdict


class HandClient:
    """A client played by hand: its own socket, sender and receiver; sends what it is told."""

    def __init__(self, url: str):
        host, port = url.removeprefix("udp://").rsplit(":", 1)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.settimeout(WAIT_S)
        self.sock.connect((host, int(port)))
        self.sender, self.receiver = Sender(KEY), Receiver(KEY, kinds=FROM_SERVER)

    def send(self, kind, fields) -> None:
        self.sock.send(self.sender.encode(kind, fields))

    def next(self, kind):
        """The next accepted message of ``kind`` (others are skipped)."""
        while True:
            message = self.receiver.accept(self.sock.recv(2048))
            if message is not None and message.kind is kind:
                return message

    def hello(self, steps: int) -> None:
        self.send(
            Kind.HELLO,
            {
                "steps": steps,
                "dt_s": DT,
                "fs_hz": FS,
                "profile": profile_code("quadratic"),
                "config_digest": config_digest(CONFIG_BYTES),
            },
        )
        assert self.next(Kind.WELCOME).fields.status is WelcomeStatus.ACCEPTED

    def target(self, step: int, d: float, v: float = 0.0, a: float = 0.0, d_next: float | None = None):
        targets = StepTargets(t=step * DT, d=d, v=v, a=a, d_next=d if d_next is None else d_next)
        self.send(Kind.TARGET, target_fields(step, targets))

    def close(self) -> None:
        self.sock.close()


def _serve(tmp_path):
    test = build(config_from_dict(CONFIG))
    server = TableServer(test, CONFIG_BYTES, KEY, bind="127.0.0.1:0", log=tmp_path / "server.h5")
    out: dict = {}
    thread = threading.Thread(target=lambda: out.setdefault("summary", server.serve()), daemon=True)
    thread.start()
    return test, server, thread, out


def _finish(client, thread, out):
    client.send(Kind.BYE, {"steps": 0})
    thread.join(WAIT_S)
    assert not thread.is_alive(), "the server did not end its session"
    client.close()
    return out["summary"]


@pytest.mark.parametrize("step", [0, 3])
def test_a_discontinuous_target_is_refused_before_it_is_commanded(tmp_path, step):
    # at rest (step 0), or after three steps held at rest: a TARGET of 0.2 m at once is refused as
    # TARGET_DISCONTINUOUS (0.2 m in one sample is 409.6 m/s against 0.6 m/s), none of its samples
    # is commanded, the ramp starts from the last command given (rest), and no command step of the
    # whole log, the first one included, exceeds v_max/fs
    test, server, thread, out = _serve(tmp_path)
    client = HandClient(server.url)
    client.hello(server.steps)
    for i in range(step):
        client.target(i, 0.0)
        assert client.next(Kind.REPLY).fields.step == i
    client.target(step, 0.2)
    trip = client.next(Kind.TRIP).fields
    assert trip.reason is TripReason.TARGET_DISCONTINUOUS
    # the rate of the jump, 0.2 m per sample, plus the ground's own motion over it (μm: < 1e-5 relative)
    assert trip.value == pytest.approx(0.2 * FS, rel=1e-5)
    summary = _finish(client, thread, out)
    assert summary["trip"]["reason"] == "TARGET_DISCONTINUOUS" and summary["steps_done"] == step
    assert "never commanded" in summary["trip"]["description"]
    log = read_log(tmp_path / "server.h5").groups["fast"]
    command_d = log["command_d"].to_numpy()
    assert np.max(np.abs(command_d)) < 1e-4  # the ground's motion only (μm), never toward 0.2 m
    assert np.max(np.abs(np.diff(np.concatenate([[0.0], command_d])))) <= STEP_BOUND
    assert summary["max_command_step_m"] <= STEP_BOUND
    assert np.max(np.abs(log["table_true_d"].to_numpy())) < 1e-4  # it followed the ground (μm) alone
    assert np.max(np.abs(log["valve_command"].to_numpy())) < 1.0  # no valve kick (limit 10 V)
    assert test.hybrid.table.limits.velocity_m_s == V_MAX


def test_max_command_step_counts_the_first_command(tmp_path):
    # a TARGET that starts 0.2 mm away (under v_max/fs = 0.29 mm, so it is accepted) moves the first
    # command by 0.2 mm from rest: max_command_step_m must see that step 0 too
    _, server, thread, out = _serve(tmp_path)
    client = HandClient(server.url)
    client.hello(server.steps)
    client.target(0, 2e-4, d_next=2e-4)
    assert client.next(Kind.REPLY).fields.step == 0
    client.send(Kind.ABORT, {"reason": 1})
    summary = _finish(client, thread, out)
    assert summary["trip"]["reason"] == "ABORT"
    assert summary["max_command_step_m"] == pytest.approx(2e-4, rel=1e-9)


def test_the_offline_loop_refuses_the_same_step():
    # Reference: the same check in HybridTest's Python loop: a structure whose targets are driven by
    # hand is not available offline, so a 5 mm stroke refuses a led command there, as the server does
    limits = {"stroke_m": 0.005, "velocity_m_s": 0.6, "acceleration_m_s2": 15.0, "valve_v": 10.0}
    config = {**CONFIG, "table": {"kind": "paper", "limits": limits}, "test": {"dt_s": DT, "duration_s": 2.0}}
    config["motion"] = {"synthetic": True, "pga_m_s2": 3.0}
    test = build(config_from_dict(config))
    run = HybridTest(test.frame, test.specimen, test.table, test.controller, dt=DT, engine="python").run(
        test.ground, duration=test.duration
    )
    trip = run.summary["abort"]
    assert trip["limit"] == "target_out_of_range" and trip["time_s"] * 256 == round(trip["time_s"] * 256)
    assert np.max(np.abs(np.diff(run["fast"]["command_d"]))) <= STEP_BOUND


# ------------------------------------------------------------------------ fuzzed receiver, flood


def _tagged(kind, payload: bytes, seq: int, version: int = PROTOCOL_VERSION) -> bytes:
    """A datagram of raw ``payload`` bytes with a correct tag: authentic, whatever its content."""
    body = struct.pack("<4sHHQdI", MAGIC, version, int(kind), seq, 0.0, len(payload)) + payload
    return body + hmac.digest(KEY, body, hashlib.sha256)


def _garbage(draw, seq: int, valid: bytes):
    """One hostile datagram and the rejection it must get (None: any rejection)."""
    kind = draw(st.sampled_from(["bytes", "truncated", "flipped", "nan", "oversize", "unexpected"]))
    if kind == "bytes":
        return draw(st.binary(max_size=1100)), None
    if kind == "truncated":
        return valid[: draw(st.integers(0, len(valid) - 1))], "malformed"
    if kind == "flipped":
        bit = draw(st.integers(0, 8 * len(valid) - 1))
        spoilt = bytearray(valid)
        spoilt[bit // 8] ^= 1 << (bit % 8)
        return bytes(spoilt), None
    if kind == "nan":  # a valid tag over a TARGET whose displacement is NaN
        payload = struct.pack("<Idddddi", 5, math.nan, 0.0, 0.0, 0.0, 0.0, 0)
        return _tagged(Kind.TARGET, payload, seq), "malformed"
    if kind == "oversize":
        return _tagged(Kind.TARGET, bytes(draw(st.integers(1025, 2000))), seq), "malformed"
    return _tagged(Kind.REPLY, bytes(PAYLOADS[Kind.REPLY].size), seq), "unexpected"


@settings(max_examples=300, deadline=None)
@given(st.data())
def test_fuzz_the_receiver_never_raises_never_acts_on_a_rejection_and_counts_each_class(data):
    # Reference: the receiver's contract (docs/protocol.md): a datagram is handed on only when it
    # is well framed, authentic, valid, of a kind the server receives and newer than every one
    # before; everything else is dropped and counted by its reason. A stream of the client's valid
    # TARGETs with hostile datagrams between them, each spoilt in a way a fuzzer or an attacker
    # would: the valid ones, and only they, come out, in order; every other one is counted once.
    sender, receiver = Sender(KEY), Receiver(KEY, kinds=FROM_CLIENT)
    valid_out, expected = [], {"malformed": 0, "unexpected": 0}
    hostile = 0
    for step in range(data.draw(st.integers(1, 12))):
        fields = target_fields(step, StepTargets(t=0.0, d=1e-3 * step, v=0.0, a=0.0, d_next=0.0))
        valid = sender.encode(Kind.TARGET, fields)
        for _ in range(data.draw(st.integers(0, 4))):
            datagram, reason = _garbage(data.draw, sender.next_seq + 10_000, valid)
            assert receiver.accept(datagram) is None
            hostile += 1
            if reason is not None:
                expected[reason] += 1
                assert receiver.last_rejection.reason == reason
        message = receiver.accept(valid)
        assert message is not None and message.fields.step == step
        valid_out.append(message.seq)
    counts = receiver.counts
    assert counts["accepted"] == len(valid_out) and valid_out == sorted(valid_out)
    assert sum(counts[r] for r in REJECTIONS) == hostile
    assert counts["malformed"] >= expected["malformed"] and counts["unexpected"] == expected["unexpected"]
    assert counts["lost"] == 0  # no rejected datagram moved the sequence window


def _flood(url: str, bursts, started: threading.Event, sent: list) -> None:
    """Send the seeded garbage of ``bursts`` = [(count, seconds), …] to ``url`` from a socket of its own."""
    rng = np.random.default_rng(20261222)
    pool = [rng.bytes(int(n)) for n in rng.integers(1, 1024, size=200)]
    pool += [_tagged(Kind.TARGET, rng.bytes(PAYLOADS[Kind.TARGET].size), 1)[:-1] + b"\0" for _ in range(50)]
    host, port = url.removeprefix("udp://").rsplit(":", 1)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    started.wait(WAIT_S)  # bounds the wait for the session; not a verdict
    for count, seconds in bursts:
        begin = time.monotonic()  # paces the flood; not a verdict
        for k in range(count):
            try:
                sock.sendto(pool[k % len(pool)], (host, int(port)))
            except OSError:  # a full send buffer: the datagram is not sent, and not counted
                continue
            sent[0] += 1
            time.sleep(max(0.0, begin + (k + 1) * seconds / count - time.monotonic()))
    sock.close()


def test_flood_of_garbage_from_another_socket_changes_nothing_in_the_session(tmp_path):
    # 3,000 garbage datagrams in 70 ms, then 50,000 over 5 s, from another local socket during a 10 s
    # session of the paper's STST. The server's socket is connected to its client after WELCOME, so
    # the kernel queues none of them for the session; those that came before are read and counted
    # among the other senders. Reference: the offline loop (HybridTest, the Python reference), which
    # the session must equal to the bit when no REPLY missed its deadline (the flood may only cost
    # misses on this shared machine, and then the run must report them).
    key_file = generate_key(tmp_path / "stst.key")
    config = tmp_path / "paper.toml"
    config.write_text(paper_config(DT, 10.0))
    started, sent = threading.Event(), [0]
    with ServerProcess(config, key_file) as server:
        flood = threading.Thread(
            target=_flood, args=(server.url, [(3000, 0.07), (50_000, 5.0)], started, sent), daemon=True
        )
        flood.start()
        client = RealtimeClient(
            build(load_config(config)), config.read_bytes(), load_key(key_file), server.url, abort_after=10**6
        )
        started.set()
        result = client.run()
        flood.join(WAIT_S)
    assert not flood.is_alive() and sent[0] > 0
    summary, table = result.summary, server.summary
    assert summary["status"] == "ok" and summary["steps_done"] == 2560
    assert table["status"] == "ok" and table["steps_done"] == 2560 and table["samples"] == 2560 * 8
    own = table["counters"]
    assert own["accepted"] == 2 + 2560 and not any(own[r] for r in REJECTIONS) and own["lost"] == 0
    assert sum(table["counters_other"].values()) <= sent[0]  # only those read before WELCOME, if any
    assert table["pending_dropped"] == 0
    test = build(load_config(config))
    offline = HybridTest(
        test.frame, test.specimen, test.table, test.controller, dt=DT, allow_unstable=True, engine="python"
    ).run(test.ground, duration=test.duration)
    if summary["missed_deadlines"] == 0:
        for name in offline["slow"].signals:
            assert np.array_equal(result["slow"][name], offline["slow"][name]), name
    else:  # the misses are reported where a user looks: the summary and the timing of every step
        assert int(np.nansum(result["timing"]["missed"])) == summary["missed_deadlines"]


def test_key_new_writes_a_private_key_once_and_says_why_not_otherwise(tmp_path):
    from typer.testing import CliRunner

    from stst.cli import app

    runner, path = CliRunner(), tmp_path / "stst.key"
    out = runner.invoke(app, ["key", "new", str(path)])
    assert out.exit_code == 0 and oct(path.stat().st_mode & 0o777) == "0o600" and len(load_key(path)) == 32
    again = runner.invoke(app, ["key", "new", str(path)])
    assert again.exit_code == 2 and "expected a path where no file exists" in again.output
    nowhere = runner.invoke(app, ["key", "new", str(tmp_path / "none" / "k.key")])
    assert nowhere.exit_code == 2 and "expected a file in an existing folder" in nowhere.output

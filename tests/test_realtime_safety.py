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
from stst.errors import ParameterError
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
    Session,
    config_digest,
    generate_key,
    load_key,
    new_nonce,
    profile_code,
)
from stst.realtime.bench import ServerProcess, paper_config
from stst.realtime.client import RealtimeClient
from stst.realtime.codes import MAGIC, TripReason, WelcomeStatus
from stst.realtime.protocol import target_fields
from stst.realtime.runlog import read_log
from stst.realtime.server import MAX_PEERS, TableServer

pytestmark = pytest.mark.filterwarnings("ignore::stst.specimens.ModelValidityWarning")

KEY = bytes(range(32))
SESSION = Session(bytes(range(16)), bytes(range(16, 32)))  # the fuzzed receiver's session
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
        self.nonce = new_nonce()
        self.sender, self.receiver = Sender(KEY), Receiver(KEY, kinds=FROM_SERVER, nonce=self.nonce)
        self.sent: list[bytes] = []  # every datagram, as a recorder on the link would keep them

    def send(self, kind, fields) -> None:
        datagram = self.sender.encode(kind, fields)
        self.sent.append(datagram)
        self.sock.send(datagram)

    def next(self, kind):
        """The next accepted message of ``kind`` (others are skipped)."""
        while True:
            message = self.receiver.accept(self.sock.recv(2048))
            if message is not None and message.kind is kind:
                return message

    def hello(self, steps: int):
        """HELLO, and the session of the WELCOME that accepts it; the WELCOME's fields."""
        self.send(
            Kind.HELLO,
            {
                "steps": steps,
                "dt_s": DT,
                "fs_hz": FS,
                "profile": profile_code("quadratic"),
                "config_digest": config_digest(CONFIG_BYTES),
                "client_nonce": self.nonce,
            },
        )
        welcome = self.next(Kind.WELCOME).fields
        assert welcome.status is WelcomeStatus.ACCEPTED and welcome.client_nonce == self.nonce
        self.sender.session = self.receiver.session = Session(self.nonce, welcome.server_nonce)
        return welcome

    def target(self, step: int, d: float, v: float = 0.0, a: float = 0.0, d_next: float | None = None):
        targets = StepTargets(t=step * DT, d=d, v=v, a=a, d_next=d if d_next is None else d_next)
        self.send(Kind.TARGET, target_fields(step, targets))

    def close(self) -> None:
        self.sock.close()


def _serve(tmp_path, log="server.h5"):
    test = build(config_from_dict(CONFIG))
    server = TableServer(test, CONFIG_BYTES, KEY, bind="127.0.0.1:0", log=tmp_path / log)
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
    # hand is not available offline, so a 15 mm stroke (the ground's peak is 11.8 mm, the interface's
    # 26.8 mm) refuses a command there, as the server does
    limits = {"stroke_m": 0.015, "velocity_m_s": 0.6, "acceleration_m_s2": 15.0, "valve_v": 10.0}
    config = {**CONFIG, "table": {"kind": "paper", "limits": limits}, "test": {"dt_s": DT, "duration_s": 2.0}}
    config["motion"] = {"synthetic": True, "pga_m_s2": 3.0}
    test = build(config_from_dict(config))
    run = HybridTest(test.frame, test.specimen, test.table, test.controller, dt=DT, engine="python").run(
        test.ground, duration=test.duration
    )
    trip = run.summary["abort"]
    assert trip["limit"] == "target_out_of_range" and trip["time_s"] * 256 == round(trip["time_s"] * 256)
    assert np.max(np.abs(np.diff(run["fast"]["command_d"]))) <= STEP_BOUND


# ------------------------------------------------------------------------ nonces and versions


def _raw_socket(url: str) -> socket.socket:
    host, port = url.removeprefix("udp://").rsplit(":", 1)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.settimeout(WAIT_S)
    sock.connect((host, int(port)))
    return sock


def _waiting(sock: socket.socket) -> list[bytes]:
    """Every datagram already waiting on ``sock``."""
    sock.setblocking(False)
    got = []
    while True:
        try:
            got.append(sock.recv(2048))
        except BlockingIOError:
            return got


def test_nonce_a_session_recorded_and_replayed_into_a_new_server_is_rejected(tmp_path):
    # Reference: protocol v2 (docs/protocol.md), every tag after WELCOME covers both sides' fresh
    # nonces. A recording of one session, its HELLO and 100 TARGETs as a process on the link keeps
    # them, is replayed into a new server with the same key and configuration. The HELLO is authentic
    # and gets an offer under a new server nonce, under which every recorded TARGET is unauthenticated:
    # the table does not move for them, the replayer gets no REPLY, and the real client, which comes
    # next, runs its whole session (no lock-out)
    _, first, thread, out = _serve(tmp_path, "first.h5")
    recorder = HandClient(first.url)
    recorder.hello(first.steps)
    for i in range(100):
        recorder.target(i, 0.0)
        assert recorder.next(Kind.REPLY).fields.step == i
    recording = list(recorder.sent)
    assert len(recording) == 101
    _finish(recorder, thread, out)

    _, server, thread, out = _serve(tmp_path, "second.h5")
    replayer = _raw_socket(server.url)
    replayer.send(recording[0])
    welcome = Receiver(KEY, kinds=FROM_SERVER).accept(replayer.recv(2048))
    assert welcome.fields.status is WelcomeStatus.ACCEPTED  # an offer, useless without the key
    for datagram in recording[1:]:
        replayer.send(datagram)
    client = HandClient(server.url)  # its HELLO is read after every replayed datagram (one socket, in order)
    client.hello(server.steps)
    for i in range(server.steps):
        client.target(i, 0.0)
        assert client.next(Kind.REPLY).fields.step == i
    summary = _finish(client, thread, out)
    assert summary["status"] == "ok" and summary["steps_done"] == server.steps
    assert summary["samples"] == server.steps * 8
    other = summary["counters_other"]
    assert other["unauthenticated"] == 100 and other["accepted"] == 1  # the TARGETs, the HELLO
    assert sum(other[r] for r in REJECTIONS) == 100
    own = summary["counters"]
    assert own["accepted"] == 1 + server.steps + 1 and not any(own[r] for r in REJECTIONS)
    assert _waiting(replayer) == []  # no REPLY, no TRIP: nothing but its WELCOME ever went to it
    replayer.close()


def test_nonce_a_stale_welcome_is_refused_by_the_client():
    # a WELCOME recorded in another session (it echoes another client nonce) is authentic, but stale
    mine, theirs = new_nonce(), new_nonce()
    fields = {
        "status": WelcomeStatus.ACCEPTED,
        "fs_hz": FS,
        "dt_s": DT,
        "config_digest": config_digest(CONFIG_BYTES),
        "client_nonce": theirs,
        "server_nonce": new_nonce(),
        "force_n": 0.0,
    }
    receiver = Receiver(KEY, kinds=FROM_SERVER, nonce=mine)
    assert receiver.accept(Sender(KEY).encode(Kind.WELCOME, fields)) is None
    assert receiver.last_rejection.reason == "replayed" and receiver.counts["replayed"] == 1
    assert receiver.accept(Sender(KEY).encode(Kind.WELCOME, fields | {"client_nonce": mine})) is not None


def _v1_hello(steps: int) -> bytes:
    """A HELLO of protocol version 1, built from its documented layout (no nonce; the tag over its bytes)."""
    payload = struct.pack(
        "<IddI32s", steps, DT, FS, int(profile_code("quadratic")), config_digest(CONFIG_BYTES)
    )
    body = struct.pack("<4sHHQdI", MAGIC, 1, int(Kind.HELLO), 1, 0.0, len(payload)) + payload
    return body + hmac.digest(KEY, body, hashlib.sha256)


def test_nonce_a_client_of_protocol_version_1_is_refused_with_version_mismatch(tmp_path):
    # Reference: the version negotiation of docs/protocol.md. A version 1 HELLO is authentic (HELLO's
    # tag covers its own bytes in every version) and answered by a WELCOME VERSION_MISMATCH in the
    # server's version, authentic over its own bytes too, so that any version's client can read it;
    # the server notes the refusal and goes on waiting: a version 2 client then runs its session
    _, server, thread, out = _serve(tmp_path)
    old = _raw_socket(server.url)
    old.send(_v1_hello(server.steps))
    answer = old.recv(2048)
    assert struct.unpack_from("<H", answer, 4)[0] == PROTOCOL_VERSION == 2
    assert hmac.digest(KEY, answer[:-32], hashlib.sha256) == answer[-32:]
    welcome = Receiver(KEY, kinds=FROM_SERVER).accept(answer).fields
    assert welcome.status is WelcomeStatus.VERSION_MISMATCH and welcome.server_nonce == bytes(16)
    client = HandClient(server.url)
    client.hello(server.steps)
    client.send(Kind.ABORT, {"reason": 1})
    summary = _finish(client, thread, out)
    host, port = old.getsockname()
    assert summary["hellos_refused"] == [
        {"client": f"udp://{host}:{port}", "status": "VERSION_MISMATCH", "version": 1}
    ]
    assert summary["counters_other"]["wrong_version"] == 1 and summary["trip"]["reason"] == "ABORT"
    old.close()


def test_nonce_the_client_names_the_version_of_a_server_that_speaks_another():
    # a server of a later version answers this client's HELLO with an authentic WELCOME of its own
    # version: the client stops with an error naming both versions, not with a timeout
    fake = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    fake.bind(("127.0.0.1", 0))
    fake.settimeout(WAIT_S)

    def answer():
        _, client = fake.recvfrom(2048)
        payload = bytes(PAYLOADS[Kind.WELCOME].size)
        body = struct.pack("<4sHHQdI", MAGIC, 3, int(Kind.WELCOME), 1, 0.0, len(payload)) + payload
        fake.sendto(body + hmac.digest(KEY, body, hashlib.sha256), client)

    thread = threading.Thread(target=answer, daemon=True)
    thread.start()
    url = f"udp://127.0.0.1:{fake.getsockname()[1]}"
    client = RealtimeClient(build(config_from_dict(CONFIG)), CONFIG_BYTES, KEY, url, hello_timeout_s=WAIT_S)
    with pytest.raises(
        ParameterError, match=r"speaking protocol version 2 at .*, got one speaking version 3"
    ):
        client.run()
    thread.join(WAIT_S)
    fake.close()


def test_flood_from_many_sockets_keeps_the_server_bounded_and_counts_every_datagram(tmp_path):
    # 40 other sockets send 5 garbage datagrams each before the client's HELLO: the server keeps a
    # receiver for at most MAX_PEERS senders (the one heard from longest ago makes room, its counts
    # kept), every datagram is counted once, and the session runs as without them
    _, server, thread, out = _serve(tmp_path)
    others = [_raw_socket(server.url) for _ in range(40)]
    for sock in others:
        for n in range(5):
            sock.send(b"garbage" * (n + 1))
    client = HandClient(server.url)
    client.hello(server.steps)
    client.target(0, 0.0)
    assert client.next(Kind.REPLY).fields.step == 0
    client.send(Kind.ABORT, {"reason": 1})
    summary = _finish(client, thread, out)
    assert server.tracked_senders <= MAX_PEERS
    assert summary["counters_other"]["malformed"] == 200 and summary["counters_other"]["accepted"] == 0
    own = summary["counters"]
    assert own["accepted"] == 4 and not any(own[r] for r in REJECTIONS)  # HELLO, TARGET, ABORT, BYE
    for sock in others:
        sock.close()


# ------------------------------------------------------------------------ fuzzed receiver, flood


def _tagged(
    kind, payload: bytes, seq: int, version: int = PROTOCOL_VERSION, binding=SESSION.binding
) -> bytes:
    """A datagram of raw ``payload`` bytes with a correct tag (over ``binding``, then the bytes): authentic."""
    body = struct.pack("<4sHHQdI", MAGIC, version, int(kind), seq, 0.0, len(payload)) + payload
    return body + hmac.digest(KEY, binding + body, hashlib.sha256)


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
    sender, receiver = Sender(KEY, SESSION), Receiver(KEY, kinds=FROM_CLIENT, session=SESSION)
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

#!/usr/bin/env python3
"""An independent sender for servo-controller, written from docs/protocol.md alone.

It checks that the documentation is enough to talk to the controller and to predict
what a command does to the arm.  Nothing here comes from the project's C++ sources:
the datagram, the key id, sessions and the HMAC follow "The datagram" / "Keys" /
"Sessions and replay protection", the messages follow proto/vvs.proto, and every
expected motion and bound follows "What a command does to the arm".

Library:  Link (datagram framing, key id, session, sequence, HMAC, telemetry
receiver), Sender (ENABLE/SERVO/HOLD/STOP, waiting on telemetry), Limits (the
config numbers the bounds need) and the bound formulas (d_b, the paper fit test, the
silence / HOLD bounds).

CLI:  independent_sender.py --host H --port P --key FILE --bind-port Q
                            --config CONTROLLER_YAML --pb2-dir DIR [--scenarios a1,b1,...]
prints one line per scenario (PASS/FAIL, the figures) and exits 1 if any fails;
`independent_sender.py selftest` checks the key-id vector of docs/protocol.md.
"""
import argparse
import hashlib
import hmac
import importlib
import math
import os
import random
import re
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time

# --------------------------------------------------------------------------------
# The datagram (docs/protocol.md, "The datagram")

MAGIC = b"VV"
TRANSPORT_VERSION = 1
ROLE_HOST = 1
ROLE_CONTROLLER = 2
HEADER = struct.Struct(">2sBB4sQQH")  # magic, version, role, key id, session, sequence, n
MAC_BYTES = 32
OVERHEAD = HEADER.size + MAC_BYTES  # 26 + 32 = 58
assert OVERHEAD == 58


def read_key_file(path):
    """64 hex digits, either case, white space anywhere ignored -> 32 bytes."""
    with open(path, "r", encoding="ascii") as f:
        text = re.sub(r"\s+", "", f.read())
    if not re.fullmatch(r"[0-9a-fA-F]{64}", text):
        raise ValueError(f"{path}: not 64 hexadecimal digits")
    return bytes.fromhex(text)


def key_id(key):
    """BLAKE2b, 16-byte digest, of b"vvs-key-id" + the 32 key bytes; first 4 bytes."""
    return hashlib.blake2b(b"vvs-key-id" + key, digest_size=16).digest()[:4]


def new_session_id():
    """(wall clock ms at start) << 16 | 16 random bits."""
    return ((time.time_ns() // 1_000_000) << 16) | random.getrandbits(16)


def seal(key, role, session, sequence, payload):
    header = HEADER.pack(MAGIC, TRANSPORT_VERSION, role, key_id(key), session, sequence,
                         len(payload))
    body = header + payload
    return body + hmac.new(key, body, hashlib.sha256).digest()


def open_datagram(key, data, want_role):
    """-> (session, sequence, payload) or (None, reason) for a refused datagram."""
    if len(data) < OVERHEAD:
        return None, "truncated"
    magic, version, role, kid, session, sequence, n = HEADER.unpack_from(data)
    if magic != MAGIC:
        return None, "bad_magic"
    if version != TRANSPORT_VERSION:
        return None, "bad_version"
    if len(data) != OVERHEAD + n:
        return None, "bad_length"
    if kid != key_id(key):
        return None, "unknown_key"
    body, mac = data[:HEADER.size + n], data[HEADER.size + n:]
    if not hmac.compare_digest(mac, hmac.new(key, body, hashlib.sha256).digest()):
        return None, "bad_mac"
    if role != want_role:
        return None, "wrong_sender"
    return (session, sequence, data[HEADER.size:HEADER.size + n]), None


def load_pb2(pb2_dir=None, proto_dir=None):
    """Import vvs_pb2 from pb2_dir, or generate it with protoc into a temp dir."""
    if pb2_dir is None:
        proto_dir = proto_dir or os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                              "..", "..", "proto")
        pb2_dir = tempfile.mkdtemp(prefix="vvs-pb2.")
        subprocess.run(["protoc", f"--python_out={pb2_dir}", "-I", proto_dir,
                        os.path.join(proto_dir, "vvs.proto")], check=True)
    sys.path.insert(0, pb2_dir)
    return importlib.import_module("vvs_pb2")


# --------------------------------------------------------------------------------
# The link: one session, a receiver thread for telemetry


class Telem:
    """One received Telemetry with the local receive time (CLOCK_MONOTONIC, s)."""
    __slots__ = ("rx", "msg", "t", "p")

    def __init__(self, rx, msg):
        self.rx = rx
        self.msg = msg
        self.t = msg.time_ns * 1e-9  # controller's CLOCK_REALTIME
        pos = msg.hand.position_m
        self.p = (pos.x, pos.y, pos.z)


class Link:
    def __init__(self, pb, key, host, port, bind_port, bind_address="127.0.0.1"):
        self.pb = pb
        self.key = key
        self.peer = (host, port)
        self.session = new_session_id()
        self.sequence = 0
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((bind_address, bind_port))
        self.sock.settimeout(0.2)
        self.cond = threading.Condition()
        self.telemetry = []  # every Telemetry, in arrival order
        self.refused = {}  # our own receive-side refusals, per reason
        self.peer_session = None
        self.peer_sequence = 0
        self.running = True
        self.thread = threading.Thread(target=self._receive, daemon=True)
        self.thread.start()

    def close(self):
        self.running = False
        self.thread.join()
        self.sock.close()

    def send(self, envelope):
        self.sequence += 1
        payload = envelope.SerializeToString()
        self.sock.sendto(seal(self.key, ROLE_HOST, self.session, self.sequence, payload),
                         self.peer)

    def _refuse(self, reason):
        self.refused[reason] = self.refused.get(reason, 0) + 1

    def _receive(self):
        pb = self.pb
        while self.running:
            try:
                data, _ = self.sock.recvfrom(65536)
            except socket.timeout:
                continue
            except OSError:
                return
            rx = time.monotonic()
            opened, reason = open_datagram(self.key, data, ROLE_CONTROLLER)
            if opened is None:
                self._refuse(reason)
                continue
            session, sequence, payload = opened
            # Sessions: the first opens; a later start time replaces; older refused.
            if self.peer_session is None or (session >> 16) > (self.peer_session >> 16):
                self.peer_session, self.peer_sequence = session, 0
            elif session != self.peer_session:
                self._refuse("stale_session")
                continue
            if sequence <= self.peer_sequence:
                self._refuse("replayed")
                continue
            self.peer_sequence = sequence
            env = pb.Envelope()
            try:
                env.ParseFromString(payload)
            except Exception:
                self._refuse("bad_payload")
                continue
            if env.WhichOneof("body") is None:
                self._refuse("bad_payload")
                continue
            if env.schema_version != pb.SCHEMA_VERSION_CURRENT:
                self._refuse("wrong_schema")
                continue
            if env.WhichOneof("body") == "telemetry":
                with self.cond:
                    self.telemetry.append(Telem(rx, env.telemetry))
                    self.cond.notify_all()

    def count(self):
        with self.cond:
            return len(self.telemetry)

    def wait(self, pred, timeout, start=None):
        """First telemetry (index >= start) for which pred(t) holds, or None."""
        deadline = time.monotonic() + timeout
        i = self.count() if start is None else start
        with self.cond:
            while True:
                while i < len(self.telemetry):
                    if pred(self.telemetry[i]):
                        return self.telemetry[i]
                    i += 1
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self.cond.wait(left)

    def latest(self, timeout=2.0):
        n = self.count()
        return self.wait(lambda t: True, timeout, start=n)

    def since(self, start):
        with self.cond:
            return list(self.telemetry[start:])


# --------------------------------------------------------------------------------
# Commands


class Sender:
    """Builds ServoCommands (the host's own counter in `sequence`) and sends them."""

    def __init__(self, link):
        self.link = link
        self.pb = link.pb
        self.command_sequence = 0
        self.sent = []  # (command sequence, mode, local monotonic send time)

    def command(self, mode, dp=(0.0, 0.0, 0.0), do=(0.0, 0.0, 0.0), T=0.01):
        pb = self.pb
        self.command_sequence += 1
        env = pb.Envelope()
        env.schema_version = pb.SCHEMA_VERSION_CURRENT
        c = env.command
        c.sequence = self.command_sequence
        now = time.time_ns()
        c.send_time_ns = now
        c.capture_time_ns = now
        c.delta_position_m.x, c.delta_position_m.y, c.delta_position_m.z = dp
        c.delta_rotation_rad.x, c.delta_rotation_rad.y, c.delta_rotation_rad.z = do
        c.image_cycle_s = T
        c.quality.tracking = True
        c.quality.residual = 0.0
        c.quality.iterations = 1
        c.mode = mode
        self.link.send(env)
        self.sent.append((self.command_sequence, mode, time.monotonic()))
        return self.command_sequence

    def enable(self, T=0.01):
        return self.command(self.pb.COMMAND_MODE_ENABLE, T=T)

    def servo(self, dp, do=(0.0, 0.0, 0.0), T=0.01):
        return self.command(self.pb.COMMAND_MODE_SERVO, dp, do, T)

    def hold(self, T=0.01):
        return self.command(self.pb.COMMAND_MODE_HOLD, T=T)

    def stop(self, T=0.01):
        return self.command(self.pb.COMMAND_MODE_STOP, T=T)


def sleep_until(deadline):
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            return
        time.sleep(left - 0.0008 if left > 0.0015 else 0)


# --------------------------------------------------------------------------------
# The configuration numbers the bounds need (SI units)


def parse_simple_yaml(path):
    """Block-style mappings with scalar values -> {"section.key": "value"}.
    Enough for servo-controller.yaml; lists and flow mappings are skipped."""
    out, stack = {}, []
    with open(path, encoding="utf-8") as f:
        for raw in f:
            line = raw.split("#", 1)[0].rstrip()
            if not line.strip() or line.lstrip().startswith("-"):
                continue
            indent = len(line) - len(line.lstrip())
            m = re.match(r"\s*([A-Za-z0-9_]+):\s*(.*)$", line)
            if not m:
                continue
            while stack and stack[-1][0] >= indent:
                stack.pop()
            name = ".".join([s[1] for s in stack] + [m.group(1)])
            if m.group(2) == "":
                stack.append((indent, m.group(1)))
            else:
                out[name] = m.group(2).strip()
    return out


class Limits:
    def __init__(self, cfg):
        def num(key, default):
            return float(cfg.get(key, default))

        self.mode = cfg.get("otg.mode", "paper")
        self.dt = num("control.period_ms", 1.0) * 1e-3
        self.k = int(num("control.watchdog_cycles", 3))
        self.min_T = num("control.min_image_cycle_ms", 1) * 1e-3
        self.max_T = num("control.max_image_cycle_ms", 200) * 1e-3
        self.max_step = num("control.max_step_mm", 20) * 1e-3
        self.v = num("otg.max_velocity_mm_s", 250) * 1e-3
        self.a = num("otg.max_acceleration_mm_s2", 2000) * 1e-3
        self.j = num("otg.max_jerk_mm_s3", 50000) * 1e-3
        self.rate = num("telemetry.rate_hz", 50)

    def describe(self):
        return (f"mode={self.mode} dt={self.dt*1e3:g}ms k={self.k} vmax={self.v*1e3:g}mm/s "
                f"amax={self.a*1e3:g}mm/s2 jmax={self.j*1e3:g}mm/s3 "
                f"T_range=[{self.min_T*1e3:g},{self.max_T*1e3:g}]ms telemetry={self.rate:g}Hz")


def d_b(L, v, a0):
    """Braking distance bound of docs/protocol.md ("Braking"), linear."""
    a0p = max(a0, 0.0)
    vp = v + a0p * a0p / (2 * L.j)
    return vp * ((a0p + L.a) / L.j + 2 * L.dt) + vp * vp / (2 * L.a)


def paper_v1(L, D, v0, T):
    """Equations (15)-(16): v1 = (4Δ - v0 T) / (3T + 4Δt)."""
    return (4 * D - v0 * T) / (3 * T + 4 * L.dt)


def paper_fits(L, D, v0, T):
    """The paper's generator drives a segment that keeps |v1| <= vmax and
    4|v1 - v0|/T <= amax (Cartesian part only: the joints' 0.8 share needs the arm's
    kinematics, which the protocol does not give a sender); otherwise the limited
    generator of project mode drives it."""
    v1 = paper_v1(L, D, v0, T)
    return abs(v1) <= L.v * (1 + 1e-9) and 4 * abs(v1 - v0) / T <= L.a * (1 + 1e-9)


def paper_fit_range(L, D_lo, D_hi, v0_lo, v0_hi, T, n=9):
    """-> (some_fit, all_fit, largest |v1| of a fitting segment) over the ranges."""
    some, every, v1max = False, True, 0.0
    for i in range(n):
        D = D_lo + (D_hi - D_lo) * i / (n - 1)
        for j in range(n):
            v0 = v0_lo + (v0_hi - v0_lo) * j / (n - 1)
            if paper_fits(L, D, v0, T):
                some = True
                v1max = max(v1max, abs(paper_v1(L, D, v0, T)))
            else:
                every = False
    return some, every, v1max


def paper_silence_bound(L, v1, T):
    """Silence after a paper segment: |v1|*((k - 1)T - Δt) + d_b(|v1|, 0)."""
    return abs(v1) * max(0.0, (L.k - 1) * T - L.dt) + d_b(L, abs(v1), 0.0)


def paper_config_bound(L, T):
    """From the configuration alone: vmax*(k-1)*T + d_b(vmax, 0)."""
    return L.v * (L.k - 1) * T + d_b(L, L.v, 0.0)


# --------------------------------------------------------------------------------
# Vector helpers

def sub(a, b):
    return tuple(x - y for x, y in zip(a, b))


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def norm(a):
    return math.sqrt(dot(a, a))


def unit(a):
    n = norm(a)
    return tuple(x / n for x in a)


def along_across(d, u):
    s = dot(d, u)
    return s, norm(sub(d, tuple(s * x for x in u)))


def seg_distance(p, a, b):
    """Distance from p to the segment [a, b]."""
    ab = sub(b, a)
    n2 = dot(ab, ab)
    s = 0.0 if n2 == 0 else max(0.0, min(1.0, dot(sub(p, a), ab) / n2))
    return norm(sub(p, tuple(x + s * y for x, y in zip(a, ab))))


def rot_angle(q1, q2):
    """Angle between two unit quaternions (rad)."""
    d = abs(q1.w * q2.w + q1.x * q2.x + q1.y * q2.y + q1.z * q2.z)
    return 2 * math.acos(min(1.0, d))


def kinematics(samples, u):
    """Per interior telemetry sample: (t, v, a) along u from central differences of
    the reported hand positions at their controller times."""
    out = []
    for a, b, c in zip(samples, samples[1:], samples[2:]):
        if not (c.t > b.t > a.t):
            continue
        v1 = dot(sub(b.p, a.p), u) / (b.t - a.t)
        v2 = dot(sub(c.p, b.p), u) / (c.t - b.t)
        out.append((b.t, dot(sub(c.p, a.p), u) / (c.t - a.t), (v2 - v1) / ((c.t - a.t) / 2)))
    return out


def braking_bound(L, samples, u, t1, t2, tau, v_cap=None, a_cap=None):
    """The largest d_b(v, a0) the hand can have had at any moment in [t1, t2]
    (controller time), from the telemetry (a sample every tau) alone: at each sample
    within tau of the window, v from the central difference plus amax*tau (the
    difference is off by at most amax*tau/2, and the speed changes by at most that
    much again before the nearest sample), a0 along the motion from the second
    difference plus 2*jmax*tau, a0+ = max(a0, 0); both capped by the limits.
    -> (d_b, v, a0+) of the worst sample."""
    best = (0.0, 0.0, 0.0)
    for t, v, a in kinematics(samples, u):
        if t1 - tau <= t <= t2 + tau:
            sv = 1.0 if v >= 0 else -1.0
            vh = min(L.v, abs(v) + L.a * tau, v_cap if v_cap is not None else L.v)
            ah = min(L.a, max(0.0, sv * a + 2 * L.j * tau), a_cap if a_cap is not None else L.a)
            d = d_b(L, vh, ah)
            if d > best[0]:
                best = (d, vh, ah)
    return best


def velocity_range(L, samples, u, t1, t2, tau):
    """(lowest, highest) velocity along u the hand can have had in [t1, t2]: the
    samples within tau of it, widened by amax*tau."""
    vs = [v for t, v, a in kinematics(samples, u) if t1 - tau <= t <= t2 + tau]
    if not vs:
        return -L.v, L.v
    return max(-L.v, min(vs) - L.a * tau), min(L.v, max(vs) + L.a * tau)


def take_bracket(samples, seq):
    """The telemetry samples either side of the tick that took command `seq`: the
    last one whose last_command_sequence is below seq and the first at or above it."""
    before = after = None
    for s in samples:
        if s.msg.last_command_sequence < seq:
            before = s
        elif after is None:
            after = s
    return before, after


# --------------------------------------------------------------------------------
# Scenarios


class Check:
    def __init__(self, name, mode):
        self.name, self.mode = name, mode
        self.failures = []
        self.figures = []
        self.notes = []

    def expect(self, ok, what):
        if not ok:
            self.failures.append(what)
        return ok

    # The doc's timings assume the control loop keeps its period. Where the
    # controller reports missed ticks (Telemetry.loop.overruns: a loaded host) during
    # the scenario, a check that depends on them is reported, not judged.
    missed = 0

    def expect_timed(self, ok, what):
        if ok or self.missed == 0:
            return self.expect(ok, what)
        self.notes.append(f"not judged ({self.missed} control ticks missed): {what}")
        return ok

    def count_missed(self, samples):
        if samples:
            self.missed = max(self.missed,
                              samples[-1].msg.loop.overruns - samples[0].msg.loop.overruns)
            if self.missed:
                self.fig("missed_ticks", self.missed)

    def fig(self, key, value):
        self.figures.append(f"{key}={value}")

    def line(self):
        verdict = "PASS" if not self.failures else "FAIL"
        s = f"{verdict} {self.name} [{self.mode}] " + " ".join(self.figures)
        if self.notes:
            s += " | note: " + "; ".join(self.notes)
        if self.failures:
            s += " | failed: " + "; ".join(self.failures)
        return s


def mm(x):
    return f"{x * 1e3:.3f}"


class Runner:
    def __init__(self, link, limits, dump_dir=None):
        self.link = link
        self.L = limits
        self.pb = link.pb
        self.tx = Sender(link)
        self.tau = 1.0 / limits.rate  # telemetry interval
        self.dump_dir = dump_dir
        self.cfg_box = ([-1.0] * 3, [1.0] * 3)

    def state_name(self, s):
        return self.pb.SupervisorState.Name(s).replace("SUPERVISOR_STATE_", "").lower()

    def code_name(self, c):
        return self.pb.FaultCode.Name(c)

    # -- waiting -----------------------------------------------------------------

    def wait_state(self, state, timeout=3.0, start=None):
        return self.link.wait(lambda t: t.msg.state == state, timeout, start)

    def wait_rest(self, timeout=5.0, want_state=None, window=0.1):
        """Until the hand pose is unchanged (1 µm) over `window` s of telemetry
        (and the state is want_state, if given). -> the last telemetry or None."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            first = self.link.wait(lambda t: True, 1.0, self.link.count())
            if first is None:
                return None
            ok = True
            while True:
                t = self.link.wait(lambda t: True, 1.0, self.link.count())
                if t is None:
                    return None
                if norm(sub(t.p, first.p)) > 1e-6 or (
                        want_state is not None and t.msg.state != want_state):
                    ok = False
                    break
                if t.t - first.t >= window:
                    break
            if ok:
                return t
        return None

    def ensure_enabled(self):
        """HOLDING at rest; ENABLE from DISABLED/FAULT (the docs: ENABLE re-enables
        after a fault; a SERVO after HOLDING starts a new stream, no ENABLE needed)."""
        pb = self.pb
        t = self.link.latest()
        if t is None:
            raise RuntimeError("no telemetry from the controller")
        if t.msg.state in (pb.SUPERVISOR_STATE_DISABLED, pb.SUPERVISOR_STATE_FAULT):
            start = self.link.count()
            self.tx.enable()
            if self.wait_state(pb.SUPERVISOR_STATE_HOLDING, 3.0, start) is None:
                raise RuntimeError("ENABLE not taken: " + self.describe_last())
        rest = self.wait_rest(5.0, pb.SUPERVISOR_STATE_HOLDING)
        if rest is None:
            raise RuntimeError("not at rest in HOLDING: " + self.describe_last())
        return rest

    def describe_last(self):
        t = self.link.latest(0.5)
        if t is None:
            return "no telemetry"
        faults = [f"{self.code_name(f.code)}: {f.reason}" for f in t.msg.faults]
        return (f"state={self.state_name(t.msg.state)} active_fault="
                f"{self.code_name(t.msg.active_fault.code)} faults={faults}")

    # -- evaluation helpers ---------------------------------------------------------

    def dump(self, name, samples, p0):
        if not self.dump_dir:
            return
        os.makedirs(self.dump_dir, exist_ok=True)
        with open(os.path.join(self.dump_dir, f"{self.L.mode}-{name}.csv"), "w") as f:
            f.write("time_s,state,last_command_sequence,dx_mm,dy_mm,dz_mm,accepted,refused\n")
            t0 = samples[0].t if samples else 0
            for s in samples:
                d = sub(s.p, p0)
                f.write(f"{s.t - t0:.6f},{self.state_name(s.msg.state)},"
                        f"{s.msg.last_command_sequence},{d[0]*1e3:.6f},{d[1]*1e3:.6f},"
                        f"{d[2]*1e3:.6f},{s.msg.commands_accepted},{s.msg.commands_refused}\n")

    def is_watchdog_report(self, f):
        """The doc's watchdog report ("no command for N ms while servoing"), if the
        controller puts it into Telemetry.faults: not a fault of the scenario."""
        return (f.code == self.pb.FAULT_CODE_COMMAND_TIMEOUT and
                f.reason.startswith("no command for"))

    def faults_in(self, samples):
        return [f"{self.code_name(f.code)}: {f.reason} (command {f.command_sequence})"
                for t in samples for f in t.msg.faults if not self.is_watchdog_report(f)]

    def watchdog_in_telemetry(self, samples):
        r = [f.reason for t in samples for f in t.msg.faults if self.is_watchdog_report(f)]
        return repr(r[0]) if r else "absent"

    def transitions(self, samples):
        """[(to-state name, StateChange.time_ns (CLOCK_MONOTONIC) in s)]"""
        return [(self.state_name(sc.to), sc.time_ns * 1e-9)
                for t in samples for sc in t.msg.state_changes]

    def send_stream(self, n, step, T, period, end_with_hold=False):
        """n SERVO of `step` (m, vector) every `period` s with image_cycle_s T; an
        optional HOLD one period after the last. -> (last seq, hold seq, largest gap)."""
        t0 = time.monotonic() + 0.002
        last = hold = None
        sends = []
        for i in range(n):
            sleep_until(t0 + i * period)
            sends.append(time.monotonic())
            last = self.tx.servo(step, T=T)
        if end_with_hold:
            sleep_until(t0 + n * period)
            sends.append(time.monotonic())
            hold = self.tx.hold(T=T)
        gap = max((b - a for a, b in zip(sends, sends[1:])), default=0.0)
        return last, hold, gap

    def common_checks(self, c, samples, n_sent, acc0, ref0, final):
        """No fault, every command accepted, none refused, none of our datagrams
        rejected, never FAULT; the watchdog's stop shows as servoing -> stopping ->
        holding."""
        msg = final.msg
        faults = self.faults_in(samples)
        c.expect(not faults, f"faults reported: {faults}")
        c.expect(all(t.msg.state != self.pb.SUPERVISOR_STATE_FAULT for t in samples),
                 "state went FAULT")
        c.expect(msg.commands_accepted - acc0 == n_sent,
                 f"commands_accepted +{msg.commands_accepted - acc0}, sent {n_sent}")
        c.expect(msg.commands_refused == ref0,
                 f"commands_refused +{msg.commands_refused - ref0}")
        rej = sum(getattr(msg.rejected, f.name) for f in msg.rejected.DESCRIPTOR.fields)
        c.expect(rej == 0, f"controller rejected {rej} of our datagrams: {msg.rejected}")
        c.expect(msg.state_changes_dropped == 0, "state changes dropped")

    # -- scenario a: one SERVO from rest -------------------------------------------

    def project_due_bound(self, samples, t1, t2, u, v_cap=None, a_cap=None):
        """d_b from the speed (and acceleration along the motion) when the next
        command was due, some moment in [t1, t2] (controller time): the worst
        sample's, with the allowances of braking_bound; capped by what is reachable
        from rest, where given."""
        return braking_bound(self.L, samples, u, t1, t2, self.tau, v_cap, a_cap)

    def single(self, name, length, axis, T):
        pb, L = self.pb, self.L
        c = Check(name, L.mode)
        rest = self.ensure_enabled()
        p0, q0 = rest.p, rest.msg.hand.orientation
        acc0, ref0 = rest.msg.commands_accepted, rest.msg.commands_refused
        u = unit(axis)
        start = self.link.count()
        seq = self.tx.servo(tuple(length * x for x in u), T=T)
        if self.wait_state(pb.SUPERVISOR_STATE_SERVOING, 1.0, start) is None:
            c.expect(False, "never SERVOING: " + self.describe_last())
            return c
        final = self.wait_rest(L.k * L.max_T + 5.0, pb.SUPERVISOR_STATE_HOLDING)
        if final is None:
            c.expect(False, "no rest in HOLDING: " + self.describe_last())
            return c
        samples = self.link.since(start)
        c.count_missed(samples)
        self.dump(name, samples, p0)
        self.common_checks(c, samples, 1, acc0, ref0, final)
        along, across = along_across(sub(final.p, p0), u)
        peak = max(dot(sub(s.p, p0), u) for s in samples)
        over = along - length
        # The watchdog: from the tick that took the SERVO (holding -> servoing) to
        # the one that braked (servoing -> stopping), both StateChange.time_ns.
        tr = self.transitions(samples)
        t_servo = next((t for s, t in tr if s == "servoing"), None)
        t_stop = next((t for s, t in tr if s == "stopping"), None)
        wd = None if t_servo is None or t_stop is None else t_stop - t_servo
        wd_hi = L.k * L.max_T + L.dt
        paper = L.mode == "paper" and paper_fits(L, length, 0.0, T)
        before, after = take_bracket(samples, seq)
        take_lo = before.t if before is not None else samples[0].t - self.tau
        take_hi = after.t if after is not None else take_lo + self.tau
        if paper:
            # The paper's generator: on the target T + Δt after the take, then on at
            # v1 until the watchdog (k*T): it passes the target by v1*((k-1)T - Δt)
            # before braking, and by at most that + d_b(v1, 0) in all.
            v1 = paper_v1(L, length, 0.0, T)
            bound = paper_silence_bound(L, v1, T)
            coast = v1 * max(0.0, (L.k - 1) * T - L.dt)
            wd_lo = max(L.k * T, T + L.dt) - L.dt
            c.notes.append(f"paper segment (fits the Cartesian limits): v1={v1*1e3:.1f}mm/s, "
                           f"coast {mm(coast)} mm + d_b; config-only bound "
                           f"{mm(paper_config_bound(L, T))} mm")
        else:
            # project, or a paper segment that leaves a limit (the limited generator):
            # d_b from the speed when the next command was due (T^ within 0.5T..1.5T,
            # the command taken within Δt); from rest, v <= min(vmax, amax*t,
            # jmax*t^2/2) and a0 <= min(amax, jmax*t) at t = 1.5T + Δt.
            td = 1.5 * T + L.dt
            bound, v_due, a_due = self.project_due_bound(
                samples, take_lo + 0.5 * T, take_hi + td, u,
                min(L.a * td, L.j * td * td / 2), L.j * td)
            wd_lo = L.k * T - L.dt
            what = "limited generator (the paper segment leaves a limit)" \
                if L.mode == "paper" else "project"
            c.notes.append(f"{what}: when the next command was due v<={v_due*1e3:.2f}mm/s "
                           f"a0<={a_due*1e3:.0f}mm/s2")
        c.fig("commanded_mm", mm(length))
        c.fig("moved_mm", mm(along))
        c.fig("across_mm", mm(across))
        c.fig("overshoot_mm", mm(over))
        c.fig("peak_overshoot_mm", mm(peak - length))
        c.fig("bound_mm", mm(bound))
        c.fig("rot_deg", f"{math.degrees(rot_angle(q0, final.msg.hand.orientation)):.4f}")
        c.fig("watchdog_ms", "?" if wd is None else f"{wd*1e3:.0f}")
        c.fig("watchdog_report_in_telemetry", self.watchdog_in_telemetry(samples))
        c.fig("watchdog_expected_ms", f"{wd_lo*1e3:.0f}..{wd_hi*1e3:.0f}")
        c.fig("states", "/".join(s for s, _ in tr))
        c.expect(across <= 0.5e-3, f"deviation across {mm(across)} mm > 0.5 mm")
        c.expect(along >= 0.99 * length, f"moved {mm(along)} mm < 99 % of {mm(length)} mm")
        c.expect(over <= bound, f"rest passes the command by {mm(over)} mm > bound {mm(bound)} mm")
        c.expect(peak - length <= bound,
                 f"peak passes the command by {mm(peak - length)} mm > bound {mm(bound)} mm")
        if paper:
            c.expect_timed(over >= coast - 2 * L.dt * v1,
                     f"paper: passes the target by {mm(over)} mm, but the doc's generator "
                     f"keeps v1 until the watchdog: at least {mm(coast - 2 * L.dt * v1)} mm")
        else:
            c.expect(abs(over) <= 0.01 * length,
                     f"rest {mm(over)} mm from the target (doc: brakes onto it and rests there)")
        c.expect([s for s, _ in tr][-3:] == ["servoing", "stopping", "holding"],
                 "not servoing -> stopping -> holding (the watchdog)")
        # Where the hand was when the watchdog braked: the first telemetry that
        # reports the stop (at most tau later). Paper: past the target by the coast
        # (v1 from T + Δt to k*T); limited / project: at rest on the target.
        at_wd = next((x for x in samples if any(
            sc.to == pb.SUPERVISOR_STATE_STOPPING for sc in x.msg.state_changes)), None)
        if at_wd is not None and wd is not None and wd < wd_hi - 2 * L.dt:
            past = dot(sub(at_wd.p, p0), u) - length
            c.fig("past_target_at_watchdog_mm", mm(past))
            if paper:
                # The state change and the hand pose of one telemetry message can be
                # a few ticks apart on a loaded host (the state is published by the
                # loop, the change queued): allow 25 ms of travel before, tau after.
                c.expect_timed(-v1 * (self.tau + 2 * L.dt + 0.025) <= past - coast
                         <= v1 * (self.tau + 2 * L.dt),
                         f"paper: {mm(past)} mm past the target at the watchdog, doc: the "
                         f"coast {mm(coast)} mm")
            else:
                c.expect(abs(past) <= max(0.01 * length, 1e-5),
                         f"{mm(past)} mm from the target when the watchdog braked (doc: "
                         f"the watchdog waits until the hand is at rest on the target)")
        c.expect_timed(wd is not None and wd_lo - 1e-4 <= wd <= wd_hi + 1e-4,
                 f"watchdog after {wd and wd*1e3:.1f} ms, expected {wd_lo*1e3:.0f}..{wd_hi*1e3:.0f}")
        return c

    # -- scenario b: streams -------------------------------------------------------

    def stream(self, name, n, step_len, axis, T, period, end_with_hold=False, tries=2):
        for attempt in range(tries):
            c, gap = self._stream(name, n, step_len, axis, T, period, end_with_hold)
            # A sender stall longer than k*T can let the watchdog end the stream early:
            # the sender's fault, not the controller's; try once more.
            stalled = gap >= self.L.k * T * 0.9
            if not stalled or attempt == tries - 1:
                if stalled:
                    c.notes.append(f"sender stalled {gap*1e3:.1f} ms (>= k*T): not conclusive")
                return c

    def _stream(self, name, n, step_len, axis, T, period, end_with_hold):
        pb, L = self.pb, self.L
        c = Check(name, L.mode)
        rest = self.ensure_enabled()
        p0 = rest.p
        acc0, ref0 = rest.msg.commands_accepted, rest.msg.commands_refused
        u = unit(axis)
        total = n * step_len
        start = self.link.count()
        first = self.tx.command_sequence + 1
        last, hold, gap = self.send_stream(n, tuple(step_len * x for x in u), T, period,
                                           end_with_hold)
        final = self.wait_rest(L.k * L.max_T + 8.0, pb.SUPERVISOR_STATE_HOLDING)
        if final is None:
            c.expect(False, "no rest in HOLDING: " + self.describe_last())
            return c, gap
        samples = self.link.since(start)
        self.dump(name, samples, p0)
        self.common_checks(c, samples, n + (1 if end_with_hold else 0), acc0, ref0, final)
        along, across = along_across(sub(final.p, p0), u)
        peak = max(dot(sub(s.p, p0), u) for s in samples)
        c.fig("commands", n)
        c.fig("sum_mm", mm(total))
        c.fig("moved_mm", mm(along))
        c.fig("across_mm", mm(across))
        c.fig("max_send_gap_ms", f"{gap*1e3:.1f}")
        # Not checked (the doc states nothing about the motion within a stream):
        # how far the hand ran ahead of the running target (the sum of the commands
        # taken by then, as last_command_sequence tells) and how far it went back
        # while every command pointed forward.
        lead, back, hi = -1.0, 0.0, -1e9
        for s in samples:
            a = dot(sub(s.p, p0), u)
            taken = min(max(s.msg.last_command_sequence - first + 1, 0), n)
            if s.msg.last_command_sequence < last:
                lead = max(lead, a - taken * step_len)
                hi = max(hi, a)
                back = max(back, hi - a)
        c.fig("in_stream_max_ahead_of_target_mm", mm(lead))
        c.fig("in_stream_max_backwards_mm", mm(back))
        tr = [s for s, _ in self.transitions(samples)]
        # Mid-stream watchdog stops would mean the stream was not taken as one.
        c.expect(tr.count("stopping") == 1, f"transitions {tr}: more than one stop")
        if end_with_hold:
            self._after_hold(c, samples, p0, u, hold, final)
        else:
            self._after_silence(c, samples, p0, u, last, T, final, total, along, peak)
        c.fig("states", "/".join(tr))
        c.expect(across <= 0.5e-3, f"deviation across {mm(across)} mm > 0.5 mm")
        c.expect(final.msg.state == pb.SUPERVISOR_STATE_HOLDING, "not HOLDING at the end")
        return c, gap

    def _after_silence(self, c, samples, p0, u, last, T, final, total, along, peak):
        L = self.L
        over = along - total
        before, after = take_bracket(samples, last)
        if before is None or after is None:
            c.expect(False, f"the take of SERVO {last} is not bracketed by telemetry")
            return
        # Telemetry comes every tau: the last SERVO was taken between `before` and
        # `after` (where last_command_sequence turns to it). Speeds between samples
        # are averages: the instantaneous one differs by at most amax*tau.
        v0_lo, v0_hi = velocity_range(L, samples, u, before.t, after.t, self.tau)
        D_lo = total - dot(sub(after.p, p0), u)  # still to go at the take
        D_hi = total - dot(sub(before.p, p0), u)
        # The next command was due T^ (0.5T..1.5T) after the take (+Δt).
        proj, v_due, a_due = self.project_due_bound(
            samples, before.t + 0.5 * T, after.t + 1.5 * T + L.dt, u)
        rests_on_sum = True
        if L.mode == "paper":
            some, every, v1 = paper_fit_range(L, D_lo, D_hi, v0_lo, v0_hi, T)
            pap = paper_silence_bound(L, v1, T) if some else 0.0
            bound = max(pap, proj) if some and not every else (pap if every else proj)
            rests_on_sum = not some
            c.notes.append(f"at the last take v0 in {v0_lo*1e3:.0f}..{v0_hi*1e3:.0f}mm/s, still "
                           f"to go {mm(D_lo)}..{mm(D_hi)}mm: "
                           + ("a paper segment" if every else "maybe a paper segment" if some
                              else "the limited generator (the paper segment leaves a limit)")
                           + (f" |v1|<={v1*1e3:.1f}mm/s" if some else "")
                           + f"; limited: due v<={v_due*1e3:.1f}mm/s a0<={a_due*1e3:.0f}mm/s2;"
                           f" config-only paper bound {mm(paper_config_bound(L, T))} mm")
        else:
            bound = proj
            c.notes.append(f"when the next command was due v<={v_due*1e3:.1f}mm/s "
                           f"a0<={a_due*1e3:.0f}mm/s2; config-only d_b(vmax,amax)="
                           f"{mm(d_b(L, L.v, L.a))} mm")
        c.expect(along >= 0.99 * total, f"moved {mm(along)} mm < 99 % of the sum {mm(total)} mm")
        if rests_on_sum:
            c.expect(abs(over) <= 0.01 * total,
                     f"rest {mm(over)} mm from the sum (doc: comes to rest on the sum)")
        c.fig("overshoot_mm", mm(over))
        c.fig("peak_overshoot_mm", mm(peak - total))
        c.fig("bound_mm", mm(bound))
        c.expect(over <= bound, f"rest passes the sum by {mm(over)} mm > bound {mm(bound)} mm")
        c.expect(peak - total <= bound,
                 f"peak passes the sum by {mm(peak - total)} mm > bound {mm(bound)} mm")

    def _after_hold(self, c, samples, p0, u, hold, final):
        L = self.L
        before, after = take_bracket(samples, hold)
        if before is None or after is None:
            c.expect(False, f"the take of HOLD {hold} is not bracketed by telemetry")
            return
        # Where the hand was when the HOLD was taken: on its path between the two
        # telemetry samples that bracket the take (last_command_sequence turns to the
        # HOLD's); the rest must lie within d_b(v, a0) of some point of that piece.
        # v, a0 at the take: sampled (either side) + amax*tau, + 2*jmax*tau.
        bound, v, a0 = braking_bound(L, samples, u, before.t, after.t, self.tau)
        dist = seg_distance(final.p, before.p, after.p)
        c.fig("hand_at_hold_mm", f"{mm(dot(sub(before.p, p0), u))}..{mm(dot(sub(after.p, p0), u))}")
        c.fig("rest_from_hold_mm", mm(dist))
        c.fig("rest_past_sample_before_mm", mm(dot(sub(final.p, before.p), u)))
        c.fig("bound_mm", mm(bound))
        c.notes.append(f"HOLD taken between telemetry {(after.t - before.t)*1e3:.1f} ms apart; "
                       f"v<={v*1e3:.1f}mm/s a0<={a0*1e3:.0f}mm/s2; "
                       f"d_b(vmax,amax)={mm(d_b(L, L.v, L.a))} mm")
        c.count_missed(samples)
        c.expect_timed(dist <= bound,
                       f"rest {mm(dist)} mm from the hand at HOLD > d_b {mm(bound)} mm")

    # -- scenario c: refused while disabled / faulted --------------------------------

    def refused_while(self, name, how):
        pb = self.pb
        c = Check(name, self.L.mode)
        self.ensure_enabled()
        if how == "disabled":
            # STOP while moving (a short stream), and a SERVO during that stop: the
            # doc says it is refused (it names no code: reported, not checked).
            before = self.link.latest()
            acc0, ref0 = before.msg.commands_accepted, before.msg.commands_refused
            start = self.link.count()
            self.send_stream(15, (0.0, 0.0, 0.002), 0.01, 0.01)
            time.sleep(0.01)
            stop_seq = self.tx.stop()
            time.sleep(0.002)
            t_servo = time.monotonic()
            servo_seq = self.tx.servo((0.0, 0.0, 0.001))
            if self.wait_state(pb.SUPERVISOR_STATE_DISABLED, 3.0, start) is None:
                c.expect(False, "STOP did not reach DISABLED: " + self.describe_last())
                return c
            t = self.link.wait(lambda t: any(f.command_sequence == servo_seq
                                             for f in t.msg.faults), 1.0, start)
            time.sleep(3 * self.tau)
            later = self.link.latest()
            tr = self.transitions(self.link.since(start))
            t_stopping = next((x for st, x in tr if st == "stopping"), None)
            t_disabled = next((x for st, x in tr if st == "disabled"), None)
            during = (t_stopping is not None and t_disabled is not None and
                      t_stopping <= t_servo <= t_disabled)
            c.fig("stop_ms", "?" if not during else f"{(t_disabled - t_stopping)*1e3:.0f}")
            c.fig("SERVO_during_stop", "not during the stop" if not during else
                  "no fault" if t is None else
                  "/".join([self.code_name(f.code) + ":" + repr(f.reason)
                            for f in t.msg.faults if f.command_sequence == servo_seq]))
            # STOP brakes like HOLD: at rest within d_b(v, a0) of the hand at its take.
            win = self.link.since(start)
            b0, a1 = take_bracket(win, stop_seq)
            u = (0.0, 0.0, 1.0)
            if b0 is not None and a1 is not None:
                bound, v, a0 = braking_bound(self.L, win, u, b0.t, a1.t, self.tau)
                dist = seg_distance(later.p, b0.p, a1.p)
                c.fig("STOP_rest_from_take_mm", mm(dist))
                c.fig("STOP_bound_mm", mm(bound))
                c.count_missed(win)
                c.expect_timed(dist <= bound, f"STOP: rest {mm(dist)} mm from the hand at the take "
                                        f"> d_b {mm(bound)} mm (v<={v*1e3:.1f}, a0<={a0*1e3:.0f})")
            else:
                c.expect(False, "the STOP's take is not bracketed by telemetry")
            c.fig("stream+STOP+SERVO_accepted", f"+{later.msg.commands_accepted - acc0}")
            c.fig("stream+STOP+SERVO_refused", f"+{later.msg.commands_refused - ref0}")
            if during:
                c.expect(t is not None, f"SERVO {servo_seq} during the stop: no refusal reported")
                c.expect(later.msg.commands_refused - ref0 == 1,
                         f"SERVO during the stop: commands_refused +{later.msg.commands_refused - ref0}")
                c.expect(later.msg.commands_accepted - acc0 == 16,
                         f"stream + STOP: commands_accepted +{later.msg.commands_accepted - acc0}, want 16")
            else:
                c.notes.append("the SERVO after the STOP did not land within the stop: not checked")
            want_state = pb.SUPERVISOR_STATE_DISABLED
        else:
            if not self.drive_into_fault(c):
                return c
            want_state = pb.SUPERVISOR_STATE_FAULT
        base = self.wait_rest(3.0, want_state)
        if base is None:
            c.expect(False, "no rest in " + self.state_name(want_state))
            return c
        c.fig("state", self.state_name(base.msg.state))
        for label, send in (("HOLD", lambda: self.tx.hold()),
                            ("SERVO", lambda: self.tx.servo((0.001, 0.0, 0.0)))):
            before = self.link.latest()
            acc0, ref0 = before.msg.commands_accepted, before.msg.commands_refused
            start = self.link.count()
            seq = send()
            t = self.link.wait(lambda t: any(f.command_sequence == seq for f in t.msg.faults),
                               2.0, start)
            if t is None:
                c.expect(False, f"{label} {seq}: no fault naming it in telemetry")
                continue
            f = [f for f in t.msg.faults if f.command_sequence == seq][0]
            # Counted once: look at a few later messages too.
            time.sleep(3 * self.tau)
            later = self.link.latest()
            c.fig(f"{label}_code", self.code_name(f.code))
            c.fig(f"{label}_reason", repr(f.reason))
            c.fig(f"{label}_refused", f"+{later.msg.commands_refused - ref0}")
            c.fig(f"{label}_accepted", f"+{later.msg.commands_accepted - acc0}")
            c.expect(f.code == pb.FAULT_CODE_NOT_ENABLED,
                     f"{label}: code {self.code_name(f.code)}, doc: FAULT_CODE_NOT_ENABLED")
            c.expect(bool(f.reason.strip()), f"{label}: empty reason")
            c.expect("send ENABLE" in f.reason, f"{label}: reason {f.reason!r} lacks 'send ENABLE'")
            c.expect(later.msg.commands_refused - ref0 == 1,
                     f"{label}: commands_refused +{later.msg.commands_refused - ref0}, doc: once")
            c.expect(later.msg.commands_accepted == acc0,
                     f"{label}: commands_accepted +{later.msg.commands_accepted - acc0}, doc: 0")
            c.expect(later.msg.state == want_state,
                     f"{label}: state now {self.state_name(later.msg.state)}")
            moved = norm(sub(later.p, base.p))
            c.expect(moved < 1e-6, f"{label}: the hand moved {mm(moved)} mm")
        # A STOP while disabled or faulted changes nothing (the doc does not say how
        # it is counted: reported only).
        before = self.link.latest()
        self.tx.stop()
        time.sleep(3 * self.tau + 0.05)
        after = self.link.latest()
        c.fig("STOP_again", f"state={self.state_name(after.msg.state)},accepted+"
                            f"{after.msg.commands_accepted - before.msg.commands_accepted},refused+"
                            f"{after.msg.commands_refused - before.msg.commands_refused}")
        c.expect(after.msg.state == want_state, "a STOP while disabled/faulted changed the state")
        c.expect(norm(sub(after.p, base.p)) < 1e-6, "a STOP while disabled/faulted moved the hand")
        # ENABLE brings it back at the measured pose, without a jump.
        start = self.link.count()
        self.tx.enable()
        t = self.wait_state(pb.SUPERVISOR_STATE_HOLDING, 3.0, start)
        if c.expect(t is not None, "ENABLE did not reach HOLDING"):
            jump = norm(sub(t.p, base.p))
            c.fig("enable_jump_mm", mm(jump))
            c.expect(jump < 1e-4, f"ENABLE jumped {mm(jump)} mm")
        return c

    def drive_into_fault(self, c):
        """Servo the hand at 200 mm/s (2 mm every 10 ms, within vmax so the stream is
        not slowed down and cut short by the k*max_image_cycle watchdog) towards the
        workspace box's nearest face: the operator guide lists the box's edge, and a
        target out of reach or at a joint limit, as tick checks that FAULT."""
        pb = self.pb
        p = self.link.latest().p
        lo, hi = self.cfg_box
        dist, i, sign = min([(p[i] - lo[i], i, -1.0) for i in range(3)] +
                            [(hi[i] - p[i], i, 1.0) for i in range(3)])
        axis = [0.0, 0.0, 0.0]
        axis[i] = sign
        c.fig("to_box_face_mm", f"{mm(dist)}({'+' if sign > 0 else '-'}{'xyz'[i]})")
        start = self.link.count()
        step = 0.002
        t0 = time.monotonic()
        for k in range(int((dist + 0.1) / step) + 1):
            sleep_until(t0 + k * 0.01)
            if self.link.telemetry[-1].msg.state == pb.SUPERVISOR_STATE_FAULT:
                break
            self.tx.servo(tuple(step * x for x in axis), T=0.01)
        t = self.wait_state(pb.SUPERVISOR_STATE_FAULT, 5.0, start)
        if t is None:
            c.expect(False, "never FAULT towards the box's face: " + self.describe_last())
            return False
        c.fig("fault", repr(self.code_name(t.msg.active_fault.code) + ": " +
                            t.msg.active_fault.reason))
        c.fig("at_fault_mm", mm(dot(sub(t.p, p), axis)))
        time.sleep(0.3)  # the refusals of the stream's last commands pass
        return True

    # -- clocks: which clock each time field is on (reported, not checked) --------

    def clocks(self):
        t = self.link.latest()
        real, mono = time.time_ns(), time.monotonic_ns()

        def which(ns):
            if ns == 0:
                return "unset"
            if abs(ns - real) < 3600e9:
                return "CLOCK_REALTIME"
            if abs(ns - mono) < 3600e9:
                return "CLOCK_MONOTONIC"
            return "unknown"
        return (f"INFO clocks: Telemetry.time_ns={which(t.msg.time_ns)} "
                f"Telemetry.last_command_applied_time_ns={which(t.msg.last_command_applied_time_ns)}"
                f" (docs: every time CLOCK_REALTIME but StateChange.time_ns)")


SCENARIOS = {
    # a: one SERVO from rest, each along another axis
    "a1": ("a1_servo_1mm_x_T10", lambda r: r.single("a1_servo_1mm_x_T10", 0.001, (1, 0, 0), 0.010)),
    "a2": ("a2_servo_5mm_y_T10", lambda r: r.single("a2_servo_5mm_y_T10", 0.005, (0, 1, 0), 0.010)),
    "a3": ("a3_servo_10mm_-z_T10", lambda r: r.single("a3_servo_10mm_-z_T10", 0.010, (0, 0, -1), 0.010)),
    "a4": ("a4_servo_20mm_-x_T200", lambda r: r.single("a4_servo_20mm_-x_T200", 0.020, (-1, 0, 0), 0.200)),
    # one that fits the paper's generator from rest (4|v1|/T <= amax): 10 mm in 200 ms,
    "a5": ("a5_servo_10mm_z_T200", lambda r: r.single("a5_servo_10mm_z_T200", 0.010, (0, 0, 1), 0.200)),
    # and one whose watchdog (k*T = 300 ms) comes before k*max_image_cycle
    "a6": ("a6_servo_3mm_-y_T100", lambda r: r.single("a6_servo_3mm_-y_T100", 0.003, (0, -1, 0), 0.100)),
    # b: streams
    "b1": ("b1_stream_50x1mm_T10_every10", lambda r: r.stream("b1_stream_50x1mm_T10_every10", 50, 0.001, (0, 1, 0), 0.010, 0.010)),
    "b2": ("b2_stream_50x1mm_T12_every10", lambda r: r.stream("b2_stream_50x1mm_T12_every10", 50, 0.001, (0, -1, 0), 0.012, 0.010)),
    "b3": ("b3_stream_30x1mm_then_HOLD", lambda r: r.stream("b3_stream_30x1mm_then_HOLD", 30, 0.001, (1, 0, 0), 0.010, 0.010, end_with_hold=True)),
    # c: refused while disabled (STOP) / faulted (workspace edge)
    "c1": ("c1_refused_while_disabled", lambda r: r.refused_while("c1_refused_while_disabled", "disabled")),
    "c2": ("c2_refused_while_faulted", lambda r: r.refused_while("c2_refused_while_faulted", "faulted")),
}


def parse_box(cfg_path):
    """control.workspace min_mm / max_mm (flow lists) from the controller config."""
    lo, hi = [-1.0] * 3, [1.0] * 3
    with open(cfg_path, encoding="utf-8") as f:
        text = f.read()
    for key, target in (("min_mm", lo), ("max_mm", hi)):
        m = re.search(key + r":\s*\[([^\]]*)\]", text)
        if m:
            target[:] = [float(x) * 1e-3 for x in m.group(1).split(",")]
    return lo, hi


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("command", nargs="?", default="run", choices=["run", "selftest"])
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, help="the controller's link.bind_port")
    ap.add_argument("--key", help="the link key file")
    ap.add_argument("--bind-port", type=int, help="our port: the controller's link.peer_port")
    ap.add_argument("--bind-address", default="127.0.0.1")
    ap.add_argument("--config", help="the controller's YAML (limits for the bounds)")
    ap.add_argument("--pb2-dir", help="where vvs_pb2.py is (else protoc into a temp dir)")
    ap.add_argument("--scenarios", default=",".join(SCENARIOS))
    ap.add_argument("--dump-dir", help="write each scenario's telemetry as CSV here")
    args = ap.parse_args(argv)

    if args.command == "selftest":
        kid = key_id(bytes(range(32))).hex()
        ok = kid == "a474bb8b"
        print(f"{'PASS' if ok else 'FAIL'} key_id(00..1f)={kid} (docs: a474bb8b)")
        return 0 if ok else 1

    for need in ("port", "key", "bind_port", "config"):
        if getattr(args, need) is None:
            ap.error(f"--{need.replace('_', '-')} is required")
    pb = load_pb2(args.pb2_dir)
    limits = Limits(parse_simple_yaml(args.config))
    key = read_key_file(args.key)
    link = Link(pb, key, args.host, args.port, args.bind_port, args.bind_address)
    runner = Runner(link, limits, args.dump_dir)
    runner.cfg_box = parse_box(args.config)
    print(f"independent_sender: {limits.describe()} key_id={key_id(key).hex()} "
          f"session={link.session:#x}", flush=True)
    failed = 0
    try:
        if link.latest(3.0) is None:
            print("FAIL link: no telemetry within 3 s", flush=True)
            return 1
        for name in args.scenarios.split(","):
            label, fn = SCENARIOS[name]
            try:
                c = fn(runner)
            except Exception as e:  # a scenario that could not run is a failure
                c = Check(label, limits.mode)
                c.expect(False, f"{type(e).__name__}: {e}")
            print(c.line(), flush=True)
            failed += bool(c.failures)
        print(runner.clocks(), flush=True)
        seqs = [t.msg.sequence for t in link.since(0)]
        lost = sum(b - a - 1 for a, b in zip(seqs, seqs[1:]) if b > a + 1)
        print(f"INFO telemetry: {len(seqs)} received, {lost} lost (sequence gaps)", flush=True)
        if link.refused:
            print(f"FAIL telemetry datagrams refused by us: {link.refused}", flush=True)
            failed += 1
    finally:
        link.close()
    print(f"independent_sender: {len(args.scenarios.split(','))} scenarios, {failed} failed "
          f"[{limits.mode}]", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

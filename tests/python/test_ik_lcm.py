"""The firmware's IK server over LCM (docs/ik_lcm.md): ik_request_t on
ARMLOOP_IK_REQUEST, one ik_result_t per request on ARMLOOP_IK_RESULT, from
the real armloop_firmware of a running closed loop, talked to with the
generated Python bindings. Every request is answered with its id, garbage
included, and the answers are checked against an independent FK."""

from __future__ import annotations

import json
import math
import threading
import time

import numpy as np
import pytest

from armloop.closed_loop import ClosedLoop, lcm_url
from closed_loop_support import lcm_listening, make_config

pytestmark = pytest.mark.usefixtures("multicast", "build_dir")

TOL_M = 1e-4  # the solver's tolerance: 0.1 mm


def tsai7_fk(q: np.ndarray) -> np.ndarray:
    """End point of Tsai Table 1 (trainer's torch FK, float64)."""
    from armloop.ik.arms import TSAI7
    from armloop.ik.kinematics import fk_numpy

    return fk_numpy(TSAI7, q)


def tsai7_limits() -> tuple[np.ndarray, np.ndarray]:
    from armloop.ik.arms import TSAI7

    return np.array(TSAI7.lower), np.array(TSAI7.upper)


def twolink_fk(q: np.ndarray) -> np.ndarray:
    """The loop's two-link arm, 1 m links, in the x-y plane (arms.hpp)."""
    return np.array([math.cos(q[0]) + math.cos(q[0] + q[1]), math.sin(q[0]) + math.sin(q[0] + q[1]), 0.0])


class IkClient:
    """Sends requests and collects results by id, over one lcm.LCM."""

    def __init__(self, lc, types):
        self.lc, self.types = lc, types
        self.results: list = []
        self.arrived = threading.Condition()

    def on_result(self, _channel, data):
        msg = self.types.ik_result_t.decode(data)
        with self.arrived:
            self.results.append(msg)
            self.arrived.notify_all()

    def request(self, rid: int, arm: int, target, seed=None, n_joints=None):
        r = self.types.ik_request_t()
        r.utime = int(time.time() * 1e6)
        r.request_id = rid
        r.arm = arm
        r.target = [float(v) for v in target]
        r.has_seed = seed is not None
        padded = list(seed) if seed is not None else []
        r.seed_q = [float(v) for v in padded] + [0.0] * (7 - len(padded))
        r.n_joints = n_joints if n_joints is not None else (len(seed) if seed is not None else 0)
        return r

    def send(self, msg_or_bytes):
        """Sends one request and waits (up to 2 s) for one more answer: request
        and response, as a client would. A burst of requests beyond the
        sockets' receive buffers is lost like any UDP datagram (docs/ik_lcm.md)."""
        data = msg_or_bytes if isinstance(msg_or_bytes, (bytes, bytearray)) else msg_or_bytes.encode()
        with self.arrived:
            before = len(self.results)
        self.lc.publish("ARMLOOP_IK_REQUEST", bytes(data))
        self.wait_for(before + 1, timeout_s=2.0)

    def wait_for(self, count: int, timeout_s: float = 5.0) -> list:
        deadline = time.monotonic() + timeout_s
        with self.arrived:
            while len(self.results) < count and time.monotonic() < deadline:
                self.arrived.wait(timeout=0.05)
            return list(self.results)


def test_ik_requests_over_lcm_get_one_answer_each_with_their_id(tmp_path, lcm_types):
    Req, Res = lcm_types.ik_request_t, lcm_types.ik_result_t
    cfg = make_config(tmp_path, "iklcm", trajectory="sines:1", duration_s=8.0, clock="realtime")
    rng = np.random.default_rng(4)
    lo, hi = tsai7_limits()
    q_true = rng.uniform(lo, hi, size=(24, 7))
    targets = tsai7_fk(q_true)
    q2_true = np.array([rng.uniform(-math.pi / 2 - 1, -math.pi / 2 + 1) for _ in range(6)])
    q2_true = np.stack([q2_true, rng.choice([-1, 1], 6) * rng.uniform(0.4, 2.6, 6)], axis=1)

    with lcm_listening(lcm_url(cfg.lcm_port), {}) as lc:
        client = IkClient(lc, lcm_types)
        lc.subscribe("ARMLOOP_IK_RESULT", client.on_result)
        with ClosedLoop(cfg) as loop:
            # The server starts once the drives are armed: probe until it answers.
            deadline = time.monotonic() + 15.0
            while not client.results and time.monotonic() < deadline:
                client.lc.publish("ARMLOOP_IK_REQUEST", client.request(0, Req.ARM_TSAI7, targets[0]).encode())
                client.wait_for(1, timeout_s=0.3)
            time.sleep(0.5)  # late answers to the probes
            assert client.results, "the firmware never answered on ARMLOOP_IK_RESULT"
            with client.arrived:
                client.results.clear()

            expected = {}  # id -> what it is
            rid = 100
            for k, target in enumerate(targets):
                client.send(client.request(rid, Req.ARM_TSAI7, target))
                expected[rid] = ("tsai7", k)
                rid += 1
            # A given seed near the answer (not the net).
            client.send(client.request(rid, Req.ARM_TSAI7, targets[1], seed=q_true[1] + 0.05))
            expected[rid] = ("tsai7_seeded", 1)
            rid += 1
            for k, q in enumerate(q2_true):
                client.send(client.request(rid, Req.ARM_TWOLINK, twolink_fk(q), seed=q + 0.1))
                expected[rid] = ("twolink", k)
                rid += 1
            client.send(client.request(rid, Req.ARM_TSAI7, [1.0, 0.2, 0.3]))  # reach is ~0.72 m
            expected[rid] = ("unreachable", None)
            rid += 1
            for why, msg in (
                ("nan", client.request(rid, Req.ARM_TSAI7, [0.2, math.nan, 0.1])),
                ("inf_seed", client.request(rid + 1, Req.ARM_TSAI7, targets[2], seed=[math.inf] + [0.0] * 6)),
                ("bad_arm", client.request(rid + 2, 9, targets[2])),
                ("n_joints", client.request(rid + 3, Req.ARM_TSAI7, targets[2], seed=[0.1, 0.2])),
                ("seed_without_n", client.request(rid + 4, Req.ARM_TWOLINK, [1.0, 0.5, 0.0],
                                                  seed=[0.0, 1.0], n_joints=0)),
            ):
                client.send(msg)
                expected[msg.request_id] = ("invalid", why)
            rid += 5
            # Bytes that are not a request at all, and a request cut short:
            # the id survives in the latter (it sits right after the fingerprint).
            client.send(bytes(rng.integers(0, 256, size=37, dtype=np.uint8)))
            truncated = client.request(rid, Req.ARM_TSAI7, targets[3]).encode()[:40]
            client.send(truncated)
            expected[rid] = ("invalid", "truncated")
            rid += 1
            # Still alive after the garbage.
            client.send(client.request(rid, Req.ARM_TSAI7, targets[5]))
            expected[rid] = ("tsai7", 5)
            total = len(expected) + 1  # + the anonymous garbage
            results = client.wait_for(total, timeout_s=2.0)
            fw_rc, sim_rc = loop.wait()
    assert (fw_rc, sim_rc) == (0, 0)
    assert len(results) == total, f"{len(results)} answers for {total} requests"

    anonymous = [r for r in results if not r.request_id_known]
    assert len(anonymous) == 1 and anonymous[0].status == Res.STATUS_INVALID_INPUT
    by_id = {}
    for r in results:
        if r.request_id_known:
            assert r.request_id not in by_id, f"two answers for id {r.request_id}"
            by_id[r.request_id] = r
    assert set(by_id) == set(expected)

    times_us = []
    for i, (kind, k) in expected.items():
        r = by_id[i]
        assert r.utime > 1.6e15
        if kind in ("tsai7", "tsai7_seeded"):
            assert r.status == Res.STATUS_CONVERGED, (i, r.status, r.err_m)
            assert r.n_joints == 7 and r.arm == Req.ARM_TSAI7
            q = np.array(r.q)
            assert r.err_m < TOL_M
            assert np.linalg.norm(tsai7_fk(q) - targets[k]) < TOL_M       # FK(q) is the target
            assert np.linalg.norm(np.array(r.reached) - tsai7_fk(q)) < 1e-9  # reached = FK(q)
            assert np.all(q >= lo - 1e-12) and np.all(q <= hi + 1e-12)
            assert r.iterations >= 1 and r.solve_time_us > 0
            if kind == "tsai7_seeded":
                assert not r.net_seeded
            times_us.append(r.solve_time_us)
        elif kind == "twolink":
            assert r.status == Res.STATUS_CONVERGED and r.n_joints == 2
            q = np.array(r.q[:2])
            assert np.linalg.norm(twolink_fk(q) - twolink_fk(q2_true[k])) < TOL_M
            assert list(r.q[2:]) == [0.0] * 5
        elif kind == "unreachable":
            assert r.status == Res.STATUS_UNREACHABLE
            q = np.array(r.q)
            assert np.all(np.isfinite(q)) and math.isfinite(r.err_m)
            reach = np.linalg.norm(tsai7_fk(q))
            # The closest reach: about the distance beyond the arm's reach.
            assert r.err_m == pytest.approx(np.linalg.norm(np.array([1.0, 0.2, 0.3]) - tsai7_fk(q)), abs=1e-9)
            assert r.err_m >= np.linalg.norm([1.0, 0.2, 0.3]) - 0.7225 - 1e-9
            assert reach > 0.6
            assert r.err_m < np.linalg.norm([1.0, 0.2, 0.3]) - 0.65  # it reached out towards it
        else:
            assert r.status == Res.STATUS_INVALID_INPUT, (k, r.status)
            assert math.isinf(r.err_m) and r.iterations == 0
    print(f"\n[ik-lcm] tsai7 over LCM: {len(times_us)} solves, median {np.median(times_us):.1f} us, "
          f"max {np.max(times_us):.1f} us (solve only, firmware clock)")

    stats = json.loads((cfg.out_dir / "firmware_stats.json").read_text())
    ik = stats["ik_server"]
    n_invalid = sum(1 for kind, _ in expected.values() if kind == "invalid") + 1
    assert ik["requests"] >= total  # + the probes
    assert ik["invalid"] == n_invalid and ik["undecodable"] == 2
    assert ik["unreachable"] == 1
    # (No assertion on the loop's faults: a realtime run on a loaded host may
    # latch ENCODER_STALE, which has nothing to do with the IK server.)

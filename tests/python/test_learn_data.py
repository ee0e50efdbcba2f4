"""Issue 3, the data half: `armloop collect` records the CAN bus of the arm
driven by the ASMC (lockstep paced to 2x real time, python-can's logger),
`armloop dataset` turns
the logs into a training set from the bus alone, and the set obeys the
arm's physics.

One small collection (2 train + 1 test trajectories of 2.5 s) is shared by
the module; everything else works on its logs. The dataset reads them on
the drives' cyclic clock (auto for a lockstep manifest).
"""

from __future__ import annotations

import json
import math
import re
import shutil
import struct
from pathlib import Path

import can
import numpy as np
import pytest

from armloop import can_protocol as cp
from armloop.closed_loop import DEFAULT_DIRECTION, DEFAULT_GEAR, DEFAULT_NODES, DEFAULT_ZERO_OFFSET_REV
from armloop.learn import collect as col
from armloop.learn import dataset as ds
from armloop.learn import twolink as tl
from armloop.metrics import load_csv
from closed_loop_support import MODE_TRACK, private_ports

DURATION_S = 2.5
DT = 0.001
NAMES = {"sines_101": "train", "sines_102": "train", "sines_1": "test"}

# Physics tolerance (N m, per joint) over every sample; see
# test_dataset_obeys_the_arm_physics for what was measured.
PHYSICS_RMSE_NM = (0.3, 0.2)


def quiet(_: str) -> None:
    pass


def base(name: str) -> str:
    """sines_101_seg2 -> sines_101: a gap splits a log into NAME_seg1, NAME_seg2, ..."""
    return re.sub(r"_seg\d+$", "", name)


ATTEMPTS = 3


@pytest.fixture(scope="module")
def session(tmp_path_factory, multicast, build_dir):
    """Collect, then build the dataset; a take the host was too busy for (the
    realtime sim stalls with its process: pieces between > 5 ms gaps all
    shorter than 0.5 s) is collected again, up to ATTEMPTS times."""
    why = ""
    for attempt in range(ATTEMPTS):
        out = tmp_path_factory.mktemp("collect")
        can_port, lcm_port = private_ports()
        cfg = col.CollectConfig(out_dir=out, train=2, test=1, duration_s=DURATION_S, can_port=can_port,
                                lcm_port=lcm_port)
        manifest = col.collect(cfg, progress=False)
        dest = tmp_path_factory.mktemp("dataset")
        try:
            result = ds.build_from_paths([out], out_dir=dest)
        except ds.DatasetError as e:
            result, why = None, str(e)
        if result is not None and not result.meta["skipped"]:
            return out, manifest, dest, result, ""
        why = why or "; ".join(x["why"] for x in result.meta["skipped"])
    return out, manifest, None, None, f"{ATTEMPTS} realtime collections on a host too busy for it: {why}"


@pytest.fixture(scope="module")
def collected(session):
    return session[0], session[1]


@pytest.fixture(scope="module")
def built(session):
    if session[4]:
        pytest.skip(session[4])
    return session[2], session[3]


@pytest.fixture(scope="module")
def data(built):
    return ds.load_dataset(built[0])


def drive_train() -> ds.DriveTrain:
    return ds.DriveTrain(DEFAULT_NODES, DEFAULT_GEAR, DEFAULT_DIRECTION, DEFAULT_ZERO_OFFSET_REV)


def log_path(collected, name: str) -> Path:
    out, manifest = collected
    entry = next(e for e in manifest["trajectories"] if e["name"] == name)
    return out / entry["log"]


def read_log(path: Path) -> list[can.Message]:
    return list(can.LogReader(str(path)))


def write_log(path: Path, messages) -> Path:
    with can.Logger(str(path)) as writer:
        for m in messages:
            writer.on_message_received(m)
    return path


# ----------------------------------------------------------------------------- collect

def test_collect_manifest(collected):
    out, manifest = collected
    on_disk = json.loads((out / "collect.json").read_text())
    assert on_disk["trajectories"] == manifest["trajectories"]
    assert on_disk["format"] == "blf"
    assert on_disk["rate_hz"] == 1000
    assert on_disk["clock"] == "lockstep"
    assert on_disk["max_speed"] == 2.0
    assert on_disk["controller"] == "asmc"
    assert on_disk["drive_train"] == {"nodes": [0, 1], "gear": [20.0, 12.0], "direction": [1, -1],
                                      "zero_offset_rev": [0.125, -0.3]}
    got = [(e["name"], e["trajectory"], e["split"], e["log"]) for e in on_disk["trajectories"]]
    assert got == [("sines_101", "sines:101", "train", "logs/train/sines_101.blf"),
                   ("sines_102", "sines:102", "train", "logs/train/sines_102.blf"),
                   ("sines_1", "sines:1", "test", "logs/test/sines_1.blf")]
    for e in on_disk["trajectories"]:
        path = out / e["log"]
        assert e["duration_s"] == DURATION_S
        assert e["log_sha256"] == col.sha256_file(path)
        assert e["frames"] == len(read_log(path)), "the manifest counts every frame in the log"


def test_logs_are_python_can_logs_of_the_whole_bus(collected):
    """can.LogReader reads them; both drives' encoder estimates and torque
    commands are there at the loop rate, and the logger lost nothing."""
    out, manifest = collected
    for e in manifest["trajectories"]:
        frames = read_log(out / e["log"])
        kinds: dict[tuple[int, str], int] = {}
        for m in frames:
            node, name, _ = cp.decode(m)
            kinds[(node, name)] = kinds.get((node, name), 0) + 1
        assert kinds[(0, cp.SIM_SYNC)] >= DURATION_S * 1000, "lockstep: one Sim_Sync per step"
        for node in (0, 1):
            # lockstep: one estimate per simulated step (the run's whole life,
            # arming included) and one torque command per tracking tick
            assert kinds[(node, "Get_Encoder_Estimates")] >= DURATION_S * 1000
            assert kinds[(node, "Set_Input_Torque")] >= DURATION_S * 1000
            assert kinds[(node, "Heartbeat")] >= DURATION_S * 10
        # Keeping up: every frame the two processes sent is in the log (their
        # own counters). The rate is the arm's pace, not the logger's: on a
        # loaded host the realtime sim falls behind the wall clock.
        lg = e["logger"]
        assert lg["frames_lost"] == 0, f"{e['name']}: the processes sent {lg['frames_sent']} frames, log has {e['frames']}"
        assert lg["frames_per_s"] > 0.5 * lg["frames_per_s_expected"], lg
        assert manifest["totals"]["frames"] == sum(x["frames"] for x in manifest["trajectories"])


# ----------------------------------------------------------------------------- dataset

def test_dataset_json_contract(built, collected):
    dest, result = built
    out, manifest = collected
    meta = json.loads((dest / "dataset.json").read_text())
    assert meta["dt"] == DT
    assert meta["features"] == ["q1", "q2", "dq1", "dq2", "qdd1", "qdd2"]
    assert meta["targets"] == ["tau1", "tau2"]
    assert meta["filter"]["qdd"]["savgol_window"] == ds.DEFAULT_SAVGOL_WINDOW
    assert meta["filter"]["qdd"]["savgol_order"] == ds.DEFAULT_SAVGOL_ORDER
    assert Path(meta["source"]["manifest"]) == (out / "collect.json").resolve()
    assert {x["log"]: x["sha256"] for x in meta["source"]["logs"]} == \
        {e["log"]: e["log_sha256"] for e in manifest["trajectories"]}
    assert sorted({(base(t["name"]), t["split"]) for t in meta["trajectories"]}) == sorted(NAMES.items())
    h = __import__("hashlib").sha256()
    for t in meta["trajectories"]:
        assert set(t) >= {"name", "split", "samples", "log", "log_sha256"}
        assert t["log_sha256"] == next(e["log_sha256"] for e in manifest["trajectories"] if e["log"] == t["log"])
        h.update((dest / f"{t['name']}.npz").read_bytes())
        assert t["samples"] == len(np.load(dest / f"{t['name']}.npz")["t"])
    assert meta["dataset_sha256"] == h.hexdigest()


def test_dataset_is_reproducible(collected, built, tmp_path):
    out, _ = collected
    again = ds.build_from_paths([out], out_dir=tmp_path / "again")
    assert again.meta["dataset_sha256"] == built[1].meta["dataset_sha256"]


def test_arrays_shapes_grid_and_api(built, data):
    dest, _ = built
    assert sorted({base(t.name) for t in data.train}) == ["sines_101", "sines_102"]
    assert {base(t.name) for t in data.test} == {"sines_1"}
    for name in NAMES:
        # the whole tracking window but the gaps and the pieces dropped
        info = data.meta["decode"][name]
        span = info["t_end"] - info["t_start"]
        lost = info["dropped_s"] + sum(g["to_s"] - g["from_s"] for g in info["gaps"])
        pieces = [t for t in data.train + data.test if base(t.name) == name]
        n = sum(len(t) for t in pieces)
        # (each restart after a gap waits for the next encoder sample)
        assert (span - lost) / DT - 3 * (len(pieces) + len(info["gaps"])) <= n <= span / DT + 1
        # the firmware's 2500 ticks (those of missed deadlines skipped), at most
        # as long again on a loaded host
        assert 0.99 * DURATION_S <= span <= 2 * DURATION_S
    for traj in data.train + data.test:
        with np.load(dest / f"{traj.name}.npz") as z:
            assert sorted(z.files) == ["dq", "q", "qdd", "t", "tau"]
            for k in z.files:
                assert z[k].dtype == np.float64
        n = len(traj)
        assert n >= ds.DEFAULT_MIN_SEGMENT_S / DT - 1
        assert traj.t.shape == (n,)
        for a in (traj.q, traj.dq, traj.qdd, traj.tau):
            assert a.shape == (n, 2) and np.all(np.isfinite(a))
        steps = np.diff(traj.t)
        assert np.all(steps > 0)
        np.testing.assert_allclose(steps, DT, rtol=1e-6)
        f = traj.features()
        assert f.shape == (n, 6)
        np.testing.assert_array_equal(f, np.column_stack([traj.q[:, 0], traj.q[:, 1], traj.dq[:, 0],
                                                          traj.dq[:, 1], traj.qdd[:, 0], traj.qdd[:, 1]]))
        np.testing.assert_array_equal(traj.targets(), traj.tau)


def _best_shift(a: np.ndarray, b: np.ndarray, k0: int, w: int, shifts) -> tuple[int, float]:
    """The shift s for which b[k0 + s:][:w] is closest to a[k0:k0 + w] (median |diff|)."""
    best = None
    for s in shifts:
        if k0 + s < 0 or k0 + s + w > len(b):
            continue
        err = float(np.median(np.abs(a[k0:k0 + w] - b[k0 + s:k0 + s + w])))
        if best is None or err < best[1]:
            best = (s, err)
    return best


def test_units_match_the_firmware_and_the_desired_trajectory(collected, data):
    """q, dq and tau in joint units, as the firmware computed them from the
    same frames with drive_mapping.hpp (its per-tick trace), and q within
    the tracking error of the desired trajectory."""
    out, manifest = collected
    checked = 0
    for traj in data.train + data.test:
        entry = next(e for e in manifest["trajectories"] if e["name"] == base(traj.name))
        meta = next(e for e in data.meta["trajectories"] if e["name"] == traj.name)
        trace = load_csv(out / entry["run_dir"] / "trace.csv")
        metrics = json.loads((out / entry["run_dir"] / "metrics.json").read_text())
        if meta["t_start_s"] == 0.0:
            # start pose: hanging down, at rest
            # (the first grid point follows the first command by < 1 ms, more
            # when the host stalls the sim then)
            np.testing.assert_allclose(traj.q[0], (-math.pi / 2, 0.0), atol=5e-3)
            np.testing.assert_allclose(traj.dq[0], 0.0, atol=0.2)
        # joint ranges: sines amplitudes 0.6 / 0.8 rad about the start pose
        assert np.all(np.abs(traj.q[:, 0] + math.pi / 2) < 0.65)
        assert np.all(np.abs(traj.q[:, 1]) < 0.85)
        assert np.all(np.abs(traj.tau) <= np.array([350.0, 150.0]) + 1e-6)
        # The firmware skips the ticks of missed deadlines, so its trace
        # drifts against the grid: align per 25-sample window. There the
        # grid must carry the firmware's own measured q, dq (the same frames
        # through drive_mapping.hpp; the grid interpolates between stamps)
        # and torque, and q must be within the run's tracking error of q_d.
        # A stall inside a window breaks the alignment there, so the bound is
        # on 80 % of the windows; a unit or mapping error fails all of them.
        max_err = math.radians(metrics["max_abs_error_deg"]) + 5e-3
        chatter = ds.chatter_mask(traj.tau)
        w, shift = 25, round(meta["t_start_s"] / DT)
        checks: dict[str, list[bool]] = {"q": [], "q_d": [], "dq": [], "tau": []}
        for k0 in range(0, len(traj) - w, w):
            wide = k0 == 0 or (checks["q"] and not checks["q"][-1])
            s, err = _best_shift(traj.q[:, 0], trace["q1"], k0, w,
                                 range(shift - 60, shift + (60 if wide else 10)))
            shift = s
            i = slice(k0 + s, k0 + s + w)
            k = slice(k0, k0 + w)
            if np.any(trace["mode"][i] != MODE_TRACK):
                # a fault (a simulated-arm stall beyond the firmware's
                # encoder-stale limit) zeroes torque and q_d: nothing to track
                continue
            for j in range(2):
                # (a unit or mapping error is >= 0.04 rad; sim stalls, where the
                # firmware holds a stale estimate that the grid interpolates, ~3e-3)
                checks["q"].append(np.median(np.abs(traj.q[k, j] - trace[f"q{j + 1}"][i])) < 2e-3)
                checks["q_d"].append(np.median(np.abs(traj.q[k, j] - trace[f"qd{j + 1}"][i])) < max_err)
                if not chatter[k].any():   # in chatter dq and tau flip every tick
                    checks["dq"].append(np.median(np.abs(traj.dq[k, j] - trace[f"dq{j + 1}"][i])) < 0.02)
                    # tau[k]: the command answering sample k (tick i) after the
                    # tail of the previous one, so between the two
                    now = trace[f"tau{j + 1}"][i]
                    before = trace[f"tau{j + 1}"][k0 + s - 1:k0 + s - 1 + w] if k0 + s >= 1 else now
                    lo, hi = np.minimum(now, before), np.maximum(now, before)
                    outside = np.maximum(lo - traj.tau[k, j], 0) + np.maximum(traj.tau[k, j] - hi, 0)
                    checks["tau"].append(np.median(outside) < 0.25)
        for what, ok in checks.items():
            if ok:
                assert np.mean(ok) >= 0.8, (traj.name, what, np.mean(ok), len(ok))
        checked += len(checks["q"])
    assert checked > 0


def test_dataset_obeys_the_arm_physics(built):
    """tau from the log = M(q) qdd + C(q, dq) dq + G(q) + Fv dq + Fc sign(dq)
    of the ODE arm (nominal two-link + the sim's friction).

    Measured (lockstep collect, cyclic time base), N m, j1/j2: RMSE
    0.08-0.10 / 0.05-0.06 over every sample, ~0.1 % of the torque; no chatter
    and no irregular timing. What is left is the qdd filter (window 5) and
    ODE's integration, since the torque is known exactly. A realtime collect
    on this shared VM gave 17.8/12.8 over all samples (0.16/0.10 on the 72 %
    outside chatter): the realtime ASMC, one tick behind, chatters, and
    receive stamps cannot resolve the physics of a torque that flips by tens
    of N m every tick; that is why collect defaults to paced lockstep."""
    _, result = built
    rep = ds.physics_report(result.segments)
    total = rep["all"]
    print("physics residual:", json.dumps(total, indent=1))
    assert total["clean_fraction"] > 0.95, f"chatter or irregular timing in a lockstep log: {total}"
    for j in range(2):
        assert total["rmse_nm"][j] < PHYSICS_RMSE_NM[j], total
    # It resolves what the controller's nominal model lacks: without the
    # friction the same samples are far off.
    segs = list(result.segments.values())
    clean = np.concatenate([~ds.chatter_mask(s.tau) & ~s.irregular for s in segs])
    right = np.concatenate([s.tau - tl.plant_torque(s.q, s.dq, s.qdd) for s in segs])[clean]
    nominal = np.concatenate([s.tau - tl.inverse_dynamics(s.q, s.dq, s.qdd) for s in segs])[clean]
    rms = lambda x: np.sqrt(np.mean(x ** 2, axis=0))  # noqa: E731
    assert np.all(rms(nominal) > 2 * rms(right)), (rms(nominal), rms(right))


def test_every_format_gives_the_same_dataset(collected, built, tmp_path):
    """BLF, ASC and candump .log of the same frames: the same training set
    (ASC and candump keep microseconds)."""
    dest, result = built
    src = log_path(collected, "sines_1")
    frames = read_log(src)
    logs = [write_log(tmp_path / f"sines_1.{ext}", frames) for ext in ("asc", "log")]
    for log in logs:
        r = ds.build_dataset([ds.LogSource(log, str(log), "sines_1", "test")], drive_train(),
                             tmp_path / log.suffix[1:], warn=quiet)
        ref = {k: v for k, v in result.segments.items() if base(k) == "sines_1"}
        assert sorted(r.segments) == sorted(ref)
        for k, b in ref.items():
            a = r.segments[k]
            assert abs(len(a.t) - len(b.t)) <= 2
            # stamps rounded to 1 us may move a piece's first grid point by one
            # sample, where a command and an estimate arrived within 1 us
            def err(s):
                n = min(len(a.t) - max(s, 0), len(b.t) + min(s, 0))
                return np.max(np.abs(a.q[max(s, 0):][:n] - b.q[max(-s, 0):][:n])), s, n
            e, s, n = min(err(x) for x in (-1, 0, 1))
            aa = slice(max(s, 0), max(s, 0) + n)
            bb = slice(max(-s, 0), max(-s, 0) + n)
            assert e < 1e-5
            np.testing.assert_allclose(a.dq[aa], b.dq[bb], atol=1e-2)
            np.testing.assert_allclose(a.tau[aa], b.tau[bb], atol=0.05 + 2e-3 * np.abs(b.tau).max())


def test_explicit_logs_with_drive_train_flags(collected, built, tmp_path):
    from typer.testing import CliRunner

    from armloop.cli import app

    out, manifest = collected
    log = log_path(collected, "sines_101")
    res = CliRunner().invoke(app, ["dataset", str(log), "--out", str(tmp_path / "d"), "--nodes", "0,1",
                                   "--gear", "20,12", "--direction", "1,-1", "--zero-offset", "0.125,-0.3"])
    assert res.exit_code == 0, res.output
    d = ds.load_dataset(tmp_path / "d")
    assert {base(t.name) for t in d.train} == {"sines_101"} and d.test == []
    assert d.meta["source"]["manifest"] is None
    assert d.meta["trajectories"][0]["log_sha256"] == col.sha256_file(log)
    # the same from a drive-train JSON (a collect.json will do), as test data
    for args in (["--test-log", str(log)], [str(log), "--split", "test"]):
        dest = tmp_path / f"e{len(args)}"
        res = CliRunner().invoke(app, ["dataset", *args, "--out", str(dest),
                                       "--drive-train", str(out / "collect.json")])
        assert res.exit_code == 0, res.output
        e = ds.load_dataset(dest)
        assert e.train == [] and {base(t.name) for t in e.test} == {"sines_101"}
        assert e.meta["dataset_sha256"] == d.meta["dataset_sha256"]
    # without a drive train: told what to give
    res = CliRunner().invoke(app, ["dataset", str(log), "--out", str(tmp_path / "f")])
    assert res.exit_code == 1 and "drive train" in res.output


# ----------------------------------------------------------------------------- errors

def test_missing_log(tmp_path):
    with pytest.raises(ds.DatasetError, match="no such log file"):
        ds.decode_log(tmp_path / "nope.blf", drive_train())


def test_missing_log_named_by_the_manifest(collected, tmp_path):
    out, _ = collected
    copy = tmp_path / "c"
    shutil.copytree(out / "logs", copy / "logs")
    shutil.copy(out / "collect.json", copy / "collect.json")
    (copy / "logs" / "test" / "sines_1.blf").unlink()
    with pytest.raises(ds.DatasetError, match="sines_1.blf: no such log file"):
        ds.build_from_paths([copy], out_dir=tmp_path / "d")


def test_changed_log_is_refused(collected, tmp_path):
    out, _ = collected
    copy = tmp_path / "c"
    shutil.copytree(out / "logs", copy / "logs")
    shutil.copy(out / "collect.json", copy / "collect.json")
    frames = read_log(copy / "logs" / "test" / "sines_1.blf")
    write_log(copy / "logs" / "test" / "sines_1.blf", frames[:-10])
    with pytest.raises(ds.DatasetError, match="differs from the manifest"):
        ds.build_from_paths([copy], out_dir=tmp_path / "d")


@pytest.mark.parametrize("suffix", [".blf", ".log", ".asc", ".xyz"])
def test_garbage_file(tmp_path, suffix):
    path = tmp_path / f"garbage{suffix}"
    path.write_bytes(bytes(range(256)) * 64 + b"\nnot a can log\n(12.5) can0 zz#zz\n")
    with pytest.raises(ds.DatasetError) as e:
        ds.decode_log(path, drive_train(), warn=quiet)
    assert str(path) in str(e.value)


def test_empty_file(tmp_path):
    path = tmp_path / "empty.log"
    path.write_text("")
    with pytest.raises(ds.DatasetError, match="no CAN frames"):
        ds.decode_log(path, drive_train())


def test_log_without_encoder_frames(collected, tmp_path):
    frames = [m for m in read_log(log_path(collected, "sines_1"))
              if (m.arbitration_id & cp.CMD_MASK) != col.ENCODER_CMD]
    path = write_log(tmp_path / "no_encoder.blf", frames)
    with pytest.raises(ds.DatasetError, match="no Get_Encoder_Estimates from node 0"):
        ds.decode_log(path, drive_train())


def test_log_of_another_arm(collected):
    """Wrong node ids: said so, not an empty dataset."""
    wrong = ds.DriveTrain((2, 3), DEFAULT_GEAR, DEFAULT_DIRECTION, DEFAULT_ZERO_OFFSET_REV)
    with pytest.raises(ds.DatasetError, match="wrong --nodes"):
        ds.decode_log(log_path(collected, "sines_1"), wrong)


def _malformed(t: float) -> list[can.Message]:
    nan = struct.pack("<ff", float("nan"), 0.0)
    return [
        can.Message(timestamp=t, arbitration_id=0x009, is_extended_id=False, data=b"\x01\x02\x03"),  # short
        can.Message(timestamp=t, arbitration_id=0x029, is_extended_id=False, data=nan),     # NaN position
        can.Message(timestamp=t, arbitration_id=0x00E, is_extended_id=False, data=b"\x00" * 8),  # long
        can.Message(timestamp=t, arbitration_id=0x01F, is_extended_id=False, data=b"\x00" * 8),  # unknown
        can.Message(timestamp=t, arbitration_id=0x12345, is_extended_id=True, data=b"\x00" * 8),
        can.Message(timestamp=t, arbitration_id=0x02E, is_extended_id=False, is_remote_frame=True, dlc=4),
        can.Message(timestamp=t, arbitration_id=0x009, is_extended_id=False, is_error_frame=True),
    ]


def test_malformed_frames_are_counted_and_skipped(collected, built, tmp_path):
    frames = read_log(log_path(collected, "sines_1"))
    clean = write_log(tmp_path / "clean.blf", frames)   # the same stamps through the same writer
    mixed = []
    injected = 0
    for i, m in enumerate(frames):
        mixed.append(m)
        if i % 97 == 0:
            bad = _malformed(m.timestamp)
            mixed += bad
            injected += 1
    path = write_log(tmp_path / "mixed.blf", mixed)
    warnings = []
    log = ds.decode_log(path, drive_train(), warn=warnings.append)
    c = log.counts
    assert c["frames"] == len(mixed)
    # short encoder, long torque, unknown id, extended id, RTR of a command: malformed
    assert c["malformed"] == 5 * injected, c
    assert c["nonfinite"] == injected and c["error_frames"] == injected
    r = ds.build_dataset([ds.LogSource(path, str(path), "sines_1", "test")], drive_train(),
                         tmp_path / "d", warn=warnings.append)
    assert any("malformed" in w for w in warnings)
    ref = ds.build_dataset([ds.LogSource(clean, str(clean), "sines_1", "test")], drive_train(),
                           tmp_path / "ref", warn=quiet)
    assert sorted(r.segments) == sorted(ref.segments)
    for name, b in ref.segments.items():
        a = r.segments[name]
        assert len(a.t) == len(b.t)
        for k in ("t", "q", "dq", "qdd", "tau"):
            np.testing.assert_array_equal(getattr(a, k), getattr(b, k))


# ----------------------------------------------------------------------------- an ideal arm's log

T0_EPOCH = 1.7e9     # log stamps are epoch seconds, as python-can's


_A = tl.TwoLinkParams().a
_DELTA_E = tl.TwoLinkParams().delta_e


def _forward(q, dq, tau):
    """qdd of the plant (twolink.py's M, C, G and friction, closed form: fast)."""
    a1, a2, a3, a4, a5, a6 = _A
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    m11, m12, m22 = a1 + 2 * a3 * c2 + 2 * a4 * s2, a2 + a3 * c2 + a4 * s2, a2
    h = a3 * s2 - a4 * c2
    ce = math.cos(q[0] + q[1] - _DELTA_E)
    fv, fc = tl.SIM_FRICTION_VISCOUS, tl.SIM_FRICTION_COULOMB
    sgn = lambda v: (v > 0) - (v < 0)  # noqa: E731
    r1 = (tau[0] - (-h * dq[1] * dq[0] - h * (dq[0] + dq[1]) * dq[1]) - (a5 * math.cos(q[0]) + a6 * ce)
          - fv[0] * dq[0] - fc[0] * sgn(dq[0]))
    r2 = tau[1] - h * dq[0] * dq[0] - a6 * ce - fv[1] * dq[1] - fc[1] * sgn(dq[1])
    det = m11 * m22 - m12 * m12
    return ((m22 * r1 - m12 * r2) / det, (-m12 * r1 + m11 * r2) / det)


def _rk4(q, dq, tau, h, steps=2):
    h /= steps
    for _ in range(steps):
        k1q, k1v = dq, _forward(q, dq, tau)
        x = [(q[i] + 0.5 * h * k1q[i], dq[i] + 0.5 * h * k1v[i]) for i in (0, 1)]
        k2q, k2v = [v for _, v in x], _forward([p for p, _ in x], [v for _, v in x], tau)
        x = [(q[i] + 0.5 * h * k2q[i], dq[i] + 0.5 * h * k2v[i]) for i in (0, 1)]
        k3q, k3v = [v for _, v in x], _forward([p for p, _ in x], [v for _, v in x], tau)
        x = [(q[i] + h * k3q[i], dq[i] + h * k3v[i]) for i in (0, 1)]
        k4q, k4v = [v for _, v in x], _forward([p for p, _ in x], [v for _, v in x], tau)
        q = [q[i] + h / 6 * (k1q[i] + 2 * k2q[i] + 2 * k3q[i] + k4q[i]) for i in (0, 1)]
        dq = [dq[i] + h / 6 * (k1v[i] + 2 * k2v[i] + 2 * k3v[i] + k4v[i]) for i in (0, 1)]
    return q, dq


def ideal_arm_log(duration_s=2.0, phase_s=0.0003, period_s=DT):
    """The bus of an ideal arm: the two-link plant with the sim's friction
    integrated (RK4) under zero-order-held torques; each drive's encoder
    estimate every period, the host's command phase_s after the estimate it
    answers (computed torque + PD on a sinusoid), heartbeats at 10 Hz, IDLE
    at the end. Returns (frames, truth) with truth per encoder sample."""
    dtr = drive_train()
    q, dq = np.array([-math.pi / 2, 0.0]), np.zeros(2)
    amp, w = np.array([0.4, 0.6]), 2 * math.pi * np.array([0.4, 0.3])
    frames, truth = [], {"t": [], "q": [], "dq": [], "cmd": []}

    def frame(t, node, name, sig):
        m = cp.encode(node, name, sig)
        m.timestamp = T0_EPOCH + t
        return m

    held = tl.gravity(q)
    for k in range(int(round(duration_s / period_s))):
        t = k * period_s
        for j, node in enumerate(dtr.nodes):
            g, d, z = dtr.gear[j], dtr.direction[j], dtr.zero_offset_rev[j]
            frames.append(frame(t, node, "Get_Encoder_Estimates",
                                {"Pos_Estimate": d * q[j] * g / (2 * math.pi) + z,
                                 "Vel_Estimate": d * dq[j] * g / (2 * math.pi)}))
        if k % 100 == 0:
            for node in dtr.nodes:
                frames.append(frame(t + 1e-5, node, "Heartbeat", {"Axis_Error": 0, "Axis_State": 8,
                                                                  "Procedure_Result": 0,
                                                                  "Trajectory_Done_Flag": 0}))
        qd = np.array([-math.pi / 2, 0.0]) + amp * (1 - np.cos(w * t))
        dqd, ddqd = amp * w * np.sin(w * t), amp * w ** 2 * np.cos(w * t)
        cmd = tl.plant_torque(qd, dqd, ddqd) + 100.0 * (qd - q) + 20.0 * (dqd - dq)
        for j, node in enumerate(dtr.nodes):
            frames.append(frame(t + phase_s, node, "Set_Input_Torque",
                                {"Input_Torque": dtr.direction[j] * cmd[j] / dtr.gear[j]}))
        truth["t"].append(t), truth["q"].append(q), truth["dq"].append(dq), truth["cmd"].append(cmd)
        qs, dqs = _rk4(q.tolist(), dq.tolist(), held.tolist(), phase_s)
        qs, dqs = _rk4(qs, dqs, cmd.tolist(), period_s - phase_s)
        q, dq, held = np.array(qs), np.array(dqs), cmd
    for node in dtr.nodes:
        frames.append(frame(duration_s, node, "Set_Axis_State", {"Axis_Requested_State": 1}))
    return frames, {k: np.array(v) for k, v in truth.items()}


@pytest.fixture(scope="module")
def ideal():
    return ideal_arm_log(phase_s=0.0003)


def test_ideal_arm_log_gives_its_inverse_dynamics(tmp_path, ideal):
    """On the log of an ideal arm (exact clocks), the dataset is that arm:
    q, dq at the encoder samples, tau[k] the torque that acted over
    [t_k, t_k + dt] (the command answering sample k, after the previous one's
    last phase_s), and the physics residual is the discretisation's alone."""
    phase = 0.0003
    frames, truth = ideal
    path = write_log(tmp_path / "ideal.blf", frames)
    r = ds.build_dataset([ds.LogSource(path, str(path), "ideal", "train")], drive_train(), tmp_path / "d",
                         warn=quiet)
    seg = r.segments["ideal"]
    # the grid starts on the first encoder sample after the first command: k = 1
    n = len(seg.t)
    assert n == len(truth["t"]) - 2
    np.testing.assert_allclose(seg.t, truth["t"][1:n + 1] - truth["t"][1], atol=1e-12)
    np.testing.assert_allclose(seg.q, truth["q"][1:n + 1], atol=2e-6)      # float32 motor turns
    np.testing.assert_allclose(seg.dq, truth["dq"][1:n + 1], atol=2e-5)
    expected_tau = (phase * truth["cmd"][0:n] + (DT - phase) * truth["cmd"][1:n + 1]) / DT
    np.testing.assert_allclose(seg.tau, expected_tau, atol=1e-3)
    res = seg.tau - tl.plant_torque(seg.q, seg.dq, seg.qdd)
    # measured 0.048 / 0.030 N m: the state is taken at t_k, the torque and
    # acceleration are the interval's means (half a step of friction and
    # gravity change), plus float32 encoder values
    rmse = np.sqrt(np.mean(res[30:-30] ** 2, axis=0))     # the SG ends extrapolate
    assert np.all(rmse < 0.08), rmse
    raw = seg.tau - tl.plant_torque(seg.q, seg.dq, seg.qdd_raw)
    assert np.all(np.sqrt(np.mean(raw ** 2, axis=0)) < 0.1)
    assert not ds.chatter_mask(seg.tau).any()


def test_a_gap_splits_the_trajectory(tmp_path, ideal):
    frames, _ = ideal
    cut0 = T0_EPOCH + 1.2
    kept = [m for m in frames if not (cut0 <= m.timestamp < cut0 + 0.02)]   # 20 ms of nothing
    path = write_log(tmp_path / "gap.blf", kept)
    warnings = []
    r = ds.build_dataset([ds.LogSource(path, str(path), "gap", "train")], drive_train(),
                         tmp_path / "d", warn=warnings.append)
    assert sorted(r.segments) == ["gap_seg1", "gap_seg2"]
    assert any(re.search(r"2\d\.\d ms gap at t = 1\.19\d s \(joint 1 encoder, joint 2 encoder", w)
               for w in warnings), warnings
    one, two = r.segments["gap_seg1"], r.segments["gap_seg2"]
    assert one.t[-1] < 1.2 - 0.001 and two.t[0] >= 1.22 - 0.001
    assert np.all(np.diff(two.t) > 0) and abs(two.t[1] - two.t[0] - DT) < 1e-12
    meta = json.loads((tmp_path / "d" / "dataset.json").read_text())
    assert [t["name"] for t in meta["trajectories"]] == ["gap_seg1", "gap_seg2"]
    assert meta["decode"]["gap"]["gaps"][0]["to_s"] - meta["decode"]["gap"]["gaps"][0]["from_s"] > 0.02
    # a piece below --min-segment is dropped, with a warning
    warnings.clear()
    r = ds.build_dataset([ds.LogSource(path, str(path), "gap", "train")], drive_train(), tmp_path / "e",
                         ds.FilterConfig(min_segment_s=0.9), warn=warnings.append)
    assert sorted(r.segments) == ["gap"] and any("dropping" in w for w in warnings)


def test_load_dataset_detects_changed_files(built, tmp_path):
    dest, _ = built
    copy = tmp_path / "d"
    shutil.copytree(dest, copy)
    name = ds.load_dataset(dest).test[0].name
    with np.load(copy / f"{name}.npz") as z:
        arrays = {k: z[k] for k in z.files}
    arrays["tau"][0, 0] += 1.0
    np.savez(copy / f"{name}.npz", **arrays)
    with pytest.raises(ds.DatasetError, match="dataset_sha256"):
        ds.load_dataset(copy)
    assert len(ds.load_dataset(copy, verify=False).test) == len(ds.load_dataset(dest).test)
    with pytest.raises(ds.DatasetError, match="no dataset"):
        ds.load_dataset(tmp_path / "none")


# ----------------------------------------------------------------------------- pieces

def test_drive_mapping_matches_the_firmware_formulas():
    """drive_mapping.hpp: q = dir (pos - zero) 2 pi / gear, dq = dir vel 2 pi / gear,
    tau_joint = dir tau_motor gear; and its inverse round-trips."""
    dt_ = drive_train()
    for j in range(2):
        g, d, z = DEFAULT_GEAR[j], DEFAULT_DIRECTION[j], DEFAULT_ZERO_OFFSET_REV[j]
        q = 0.7
        pos = d * q * g / (2 * math.pi) + z          # motor_position_rev
        assert dt_.joint_position_rad(j, pos) == pytest.approx(q, abs=1e-12)
        assert dt_.joint_velocity_rad_s(j, d * 1.5 * g / (2 * math.pi)) == pytest.approx(1.5)
        assert dt_.joint_torque_nm(j, d * 30.0 / g) == pytest.approx(30.0)   # motor_torque_nm
    with pytest.raises(ds.DatasetError, match="directions"):
        ds.DriveTrain((0, 1), (1.0, 1.0), (1, 2), (0.0, 0.0))
    with pytest.raises(ds.DatasetError, match="gear"):
        ds.DriveTrain((0, 1), (0.0, 1.0), (1, 1), (0.0, 0.0))


def test_savgol_is_zero_phase_and_exact_on_polynomials():
    rng = np.random.default_rng(1)
    t = np.arange(400, dtype=float)
    for window, order in ((21, 2), (31, 3), (5, 2), (51, 4)):
        h = ds.savgol_coefficients(window, order)
        np.testing.assert_allclose(h, h[::-1], atol=1e-12)           # symmetric: no phase shift
        assert h.sum() == pytest.approx(1.0)
        poly = np.polyval(rng.normal(size=order + 1), (t - 200) / 100)
        np.testing.assert_allclose(ds.savgol_filter(poly, window, order), poly, atol=1e-9)
    # a sinusoid well inside the passband comes out unshifted
    x = np.sin(2 * np.pi * 0.004 * t)
    y = ds.savgol_filter(x, 21, 2)
    assert np.max(np.abs(y[20:-20] - x[20:-20])) < 1e-3
    # noise is reduced
    noise = rng.normal(size=2000)
    assert np.std(ds.savgol_filter(noise, 21, 2)) < 0.5 * np.std(noise)
    # short series, (N, 2) arrays
    np.testing.assert_allclose(ds.savgol_filter(np.ones((7, 2)), 21, 2), 1.0)
    with pytest.raises(ValueError):
        ds.savgol_filter(x, 20, 2)


def test_zoh_interval_mean():
    """The command in effect, averaged over each grid interval."""
    cmd_t = np.array([0.0, 1.0, 1.5, 3.0])
    cmd_v = np.array([1.0, 3.0, 5.0, 7.0])
    grid = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    np.testing.assert_allclose(ds._zoh_interval_mean(cmd_t, cmd_v, grid), [1.0, 4.0, 5.0, 7.0])


def test_twolink_reference_matches_the_closed_form():
    """Spot values of twolink_model.hpp's formulas (a1..a6 of Slotine-Li)."""
    p = tl.TwoLinkParams()
    a1, a2, a3, a4, a5, a6 = p.a
    assert a1 == pytest.approx(0.12 + 0.25 + 0.25 + 2 * 0.36 + 2.0)
    assert a2 == pytest.approx(0.25 + 0.72)
    q, dq, qdd = np.array([0.3, -0.4]), np.array([1.1, -0.7]), np.array([2.0, 3.0])
    M = tl.mass_matrix(q)
    C = tl.coriolis(q, dq)
    G = tl.gravity(q)
    h = a3 * math.sin(q[1]) - a4 * math.cos(q[1])
    assert M[0, 0] == pytest.approx(a1 + 2 * a3 * math.cos(q[1]) + 2 * a4 * math.sin(q[1]))
    assert C[1, 0] == pytest.approx(h * dq[0]) and C[1, 1] == 0.0
    assert G[1] == pytest.approx(a6 * math.cos(q[0] + q[1] - p.delta_e))
    np.testing.assert_allclose(tl.inverse_dynamics(q, dq, qdd), M @ qdd + C @ dq + G)
    # vectorised over a leading axis
    Q = np.stack([q, q]); np.testing.assert_allclose(tl.inverse_dynamics(Q, np.stack([dq, dq]),
                                                                          np.stack([qdd, qdd]))[1],
                                                      M @ qdd + C @ dq + G)
    np.testing.assert_allclose(tl.friction(dq), [2.0 * 1.1 + 1.5, 1.0 * -0.7 - 0.8])

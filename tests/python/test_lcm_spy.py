"""lcm-spy can decode every channel the firmware and the simulator publish.

A short closed loop is recorded with lcm-logger (the PyPI lcm wheel's), then
tests/java/DecodeLogCheck.java decodes every event with the build's types
jar the way lcm-spy does: fingerprint -> class through lcm.spy.LCMTypeDatabase
(ClassDiscoverer over CLASSPATH), then the class's DataInput constructor. No
type list is written down here: the check knows whatever the jar holds, and
every type of the generated Python package is sent once on a channel of its
own, so a type that does not make it into the jar (or decodes differently in
Java) fails. Nor a channel list: the channels expected in the log are the
ones the firmware's and the sim's headers declare.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import time
from collections import Counter
from pathlib import Path

import pytest
from typer.testing import CliRunner

from armloop import lcm_java, paths
from armloop.closed_loop import ClosedLoop, lcm_url
from closed_loop_support import make_config

REPO = paths.REPO_ROOT
CHECK_SOURCE = REPO / "tests" / "java" / "DecodeLogCheck.java"

# The channels are the ones the code declares (k...Channel = "NAME" in the
# firmware's and the sim's headers). Those the firmware listens on are sent by
# this test; every other one must show up by itself or in answer.
CHANNEL_HEADERS = (REPO / "firmware" / "app" / "include", REPO / "sim" / "include")
KNOWN_CHANNELS = {"ARMLOOP_STATUS", "ARMLOOP_SIM_TRUTH", "ARMLOOP_COMMAND", "ARMLOOP_ESTOP"}
SENT_BY_THE_TEST = {"ARMLOOP_COMMAND", "ARMLOOP_ESTOP", "ARMLOOP_IK_REQUEST"}
TYPE_CHANNEL_PREFIX = "SPYCHECK_"   # one default message of each generated type


def declared_channels() -> dict[str, Path]:
    found = {}
    for root in CHANNEL_HEADERS:
        for header in sorted(root.rglob("*.hpp")):
            for name in re.findall(r'k\w*Channel\s*=\s*"([A-Z0-9_]+)"', header.read_text()):
                found[name] = header
    return found


@pytest.fixture(scope="session")
def types_jar(build_dir) -> Path:
    try:
        return lcm_java.types_jar()
    except lcm_java.LcmJavaError as e:
        pytest.fail(str(e))


@pytest.fixture(scope="session")
def decode_check(tmp_path_factory, types_jar):
    """Compiles DecodeLogCheck against lcm.jar; returns run(log, with_types=True)."""
    try:
        spy_jars = lcm_java.spy_class_path()
        javac, java = lcm_java.java_executable("javac"), lcm_java.java_executable("java")
    except lcm_java.LcmJavaError as e:
        pytest.fail(str(e))
    classes = tmp_path_factory.mktemp("decode_check")
    built = subprocess.run([javac, "-Xlint:unchecked", "-d", str(classes), "-cp", str(spy_jars[0]),
                            str(CHECK_SOURCE)], capture_output=True, text=True, timeout=120)
    assert built.returncode == 0, built.stderr

    def run(log: Path, with_types: bool = True):
        # lcm-spy's own class path, and the types jar on CLASSPATH as `armloop spy` sets it.
        env = lcm_java.spy_environment(types_jar) if with_types else {
            k: v for k, v in os.environ.items() if k != "CLASSPATH"}
        cp = os.pathsep.join([*map(str, spy_jars), str(classes)] + ([str(types_jar)] if with_types else []))
        out = subprocess.run([java, "-Djava.awt.headless=true", "-cp", cp, "DecodeLogCheck", str(log)],
                             capture_output=True, text=True, timeout=120, env=env)
        return out.returncode, out.stdout + out.stderr, parse_check(out.stdout)

    return run


def parse_check(stdout: str) -> dict:
    result = {}
    for m in re.finditer(r"^channel=(\S+) events=(\d+) decoded=(\d+) unknown=(\d+) failed=(\d+) type=(\S+)$",
                         stdout, re.M):
        result[m[1]] = dict(events=int(m[2]), decoded=int(m[3]), unknown=int(m[4]), failed=int(m[5]), type=m[6])
    types = re.search(r"^types:(.*)$", stdout, re.M)
    result["_types"] = dict(t.split("=") for t in types[1].split()) if types else {}
    return result


def python_types(lcm_types) -> list:
    return [getattr(lcm_types, name) for name in sorted(dir(lcm_types))
            if hasattr(getattr(lcm_types, name), "_get_packed_fingerprint")]


def log_channels(log: Path) -> Counter:
    """Events per channel as LCM's Python reader sees the log (cross-check of the Java reader)."""
    import lcm

    log_file = lcm.EventLog(str(log), "r")
    counts = Counter(event.channel for event in log_file)
    log_file.close()
    return counts


def publish_one_of_each(lc, types) -> None:
    for t in types:
        lc.publish(TYPE_CHANNEL_PREFIX + t.__name__, t().encode())


def test_the_channel_scan_finds_the_known_channels():
    assert KNOWN_CHANNELS <= set(declared_channels()), declared_channels()


def ik_requests(lcm_types) -> list[bytes]:
    """A default (invalid) and a two-link request: the IK server answers both."""
    default = lcm_types.ik_request_t()
    twolink = lcm_types.ik_request_t()
    twolink.utime, twolink.request_id = int(time.time() * 1e6), 7
    twolink.arm = lcm_types.ik_request_t.ARM_TWOLINK
    twolink.target = [0.5, -0.6, 0.0]
    return [default.encode(), twolink.encode()]


@pytest.mark.usefixtures("multicast")
def test_every_channel_of_a_closed_loop_run_decodes_as_lcm_spy_decodes_it(tmp_path, lcm_types, decode_check):
    import lcm

    cfg = make_config(tmp_path, "spy", trajectory="sines:1", duration_s=2.0)
    url = lcm_url(cfg.lcm_port)
    log = tmp_path / "run.lcmlog"
    logger = subprocess.Popen([str(lcm_java.lcm_logger_binary()), "--lcm-url", url, "--flush-interval", "20",
                               "-f", "-q", str(log)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    lc = lcm.LCM(url)
    types = python_types(lcm_types)
    assert {t.__name__ for t in types} >= {"arm_status_t", "sim_truth_t", "operator_command_t", "estop_t"}
    expected = declared_channels()
    requests = ik_requests(lcm_types) if "ARMLOOP_IK_REQUEST" in expected else []
    try:
        # One default message of every generated type, until the logger has written something (it is up),
        # then one more round: the round it first heard may have begun before it subscribed.
        deadline = time.monotonic() + 10.0
        while not (log.exists() and log.stat().st_size > 0):
            assert time.monotonic() < deadline, "lcm-logger wrote nothing in 10 s"
            assert logger.poll() is None, logger.stdout.read()
            publish_one_of_each(lc, types)
            time.sleep(0.05)
        publish_one_of_each(lc, types)
        with ClosedLoop(cfg) as loop:
            while requests and loop.firmware.poll() is None:   # the firmware's IK server answers each
                for request in requests:
                    lc.publish("ARMLOOP_IK_REQUEST", request)
                time.sleep(0.02)
            fw_rc, sim_rc = loop.wait()
        assert (fw_rc, sim_rc) == (0, 0), (cfg.out_dir / "firmware.log").read_text()[-2000:]
        # The operator side of the firmware's LCM, after the run so the run itself is the plain one.
        command = lcm_types.operator_command_t()
        command.utime = int(time.time() * 1e6)
        command.command = lcm_types.operator_command_t.CMD_CLEAR_FAULTS
        lc.publish("ARMLOOP_COMMAND", command.encode())
        estop = lcm_types.estop_t()
        estop.utime, estop.source, estop.reason = command.utime, "test_lcm_spy", "decode check"
        lc.publish("ARMLOOP_ESTOP", estop.encode())
        time.sleep(0.3)
    finally:
        logger.send_signal(signal.SIGINT)
        logger.wait(timeout=10)

    rc, output, result = decode_check(log)
    print(output)
    java_types = result.pop("_types")
    channels = set(result)
    for channel, header in expected.items():
        hint = "" if channel in SENT_BY_THE_TEST else " (a channel the firmware listens on? send it from this test)"
        assert channel in channels, f"{channel}, declared in {header}, is not in the log{hint}\n{output}"
    for t in types:     # every generated type is in the jar and decodes there
        assert f"armloop_msgs.{t.__name__}" in java_types, (t.__name__, output)
        assert TYPE_CHANNEL_PREFIX + t.__name__ in channels, output
    python_counts = log_channels(log)
    for channel, c in result.items():
        assert c["unknown"] == 0 and c["failed"] == 0, (channel, output)
        assert c["decoded"] == c["events"] == python_counts[channel], (channel, output)
    assert rc == 0, output
    assert result["ARMLOOP_STATUS"]["type"] == "armloop_msgs.arm_status_t"
    assert result["ARMLOOP_SIM_TRUTH"]["type"] == "armloop_msgs.sim_truth_t"
    # 2000 ticks, status every 10th tick and truth every 10th step: report, the bus may drop some.
    print(f"recorded: STATUS {result['ARMLOOP_STATUS']['events']}, SIM_TRUTH {result['ARMLOOP_SIM_TRUTH']['events']}")
    assert result["ARMLOOP_STATUS"]["events"] > 50 and result["ARMLOOP_SIM_TRUTH"]["events"] > 50


def test_the_check_reports_unknown_and_undecodable_messages(tmp_path, lcm_types, decode_check):
    import lcm

    status = lcm_types.arm_status_t()
    good = status.encode()
    log = tmp_path / "bad.lcmlog"
    writer = lcm.EventLog(str(log), "w", overwrite=True)
    for i, (channel, data) in enumerate([("ARMLOOP_STATUS", good),
                                         ("ARMLOOP_GARBAGE", b"not an LCM message at all"),
                                         ("ARMLOOP_SHORT", good[:-4]),
                                         ("ARMLOOP_LONG", good + b"\x00\x01"),
                                         ("ARMLOOP_TINY", b"\x01\x02")]):
        writer.write_event(1_000_000 + i, channel, data)
    writer.close()

    rc, output, result = decode_check(log)
    assert rc == 1, output
    assert result["ARMLOOP_STATUS"] == dict(events=1, decoded=1, unknown=0, failed=0,
                                            type="armloop_msgs.arm_status_t"), output
    assert result["ARMLOOP_GARBAGE"]["unknown"] == 1, output
    assert result["ARMLOOP_TINY"]["unknown"] == 1, output     # shorter than a fingerprint
    assert result["ARMLOOP_SHORT"]["failed"] == 1, output     # right fingerprint, cut short
    assert result["ARMLOOP_LONG"]["failed"] == 1, output      # bytes left over
    assert "no type with fingerprint" in output and "bytes left after decoding" in output

    # Without the types jar (what lcm-spy shows without `armloop spy`), nothing is known.
    rc, output, result = decode_check(log, with_types=False)
    assert rc == 1 and result["ARMLOOP_STATUS"]["unknown"] == 1, output


def test_spy_command_says_what_is_missing(tmp_path, monkeypatch):
    from armloop.cli import app

    runner = CliRunner()
    monkeypatch.delenv("DISPLAY", raising=False)
    res = runner.invoke(app, ["spy"])
    assert res.exit_code == 2 and "$DISPLAY is unset" in res.output, res.output
    monkeypatch.setenv("DISPLAY", ":1999")
    monkeypatch.setenv("ARMLOOP_BUILD_DIR", str(tmp_path / "no-build"))
    res = runner.invoke(app, ["spy"])
    assert res.exit_code == 1 and "LCM types jar not found" in res.output and "build first" in res.output, res.output

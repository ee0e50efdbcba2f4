"""The suite runner must surface why a C++ test skipped."""

from armloop.test_runner import ctest_skip_reasons

LOG = """\
37/211 Testing: SocketCanBusTest.Exchanges
37/211 Test: SocketCanBusTest.Exchanges
Output:
----------------------------------------------------------
[ RUN      ] SocketCanBusTest.Exchanges
/work/main/tests/cpp/io/test_socketcan_bus.cpp:50: Skipped
no SocketCAN on this kernel: socket(PF_CAN, SOCK_RAW, CAN_RAW): Address family
not supported by protocol
[  SKIPPED ] SocketCanBusTest.Exchanges (0 ms)
<end of output>
38/211 Testing: UdpCanBus.Works
38/211 Test: UdpCanBus.Works
Output:
----------------------------------------------------------
[ RUN      ] UdpCanBus.Works
[       OK ] UdpCanBus.Works (3 ms)
<end of output>
"""


def test_skip_reasons_are_read_from_the_ctest_log():
    assert ctest_skip_reasons(LOG) == [
        ("SocketCanBusTest.Exchanges",
         "no SocketCAN on this kernel: socket(PF_CAN, SOCK_RAW, CAN_RAW): Address family not supported by protocol"),
    ]


def test_passing_tests_give_no_reasons():
    assert ctest_skip_reasons(LOG.split("38/211 Testing")[0].replace("Skipped", "ok")) == []

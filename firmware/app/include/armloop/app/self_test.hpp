// armloop_firmware --self-test: checks, on the machine it runs on, that the
// compiled NN kernels reproduce the exporter's golden vectors and that the
// ASMC reproduces reference values derived from the model equations
// (selftest/asmc_reference.py). For a board (or qemu) where the native
// GoogleTest suites do not run. Set-up code: allocates, prints.
#pragma once

#include <cstdio>

namespace armloop::app {

// Prints one line per check and a summary to `out`; returns the number of
// failed checks (0: all passed).
int run_self_test(std::FILE* out);

}  // namespace armloop::app

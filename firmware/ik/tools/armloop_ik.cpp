// armloop_ik: solves a CSV of target positions with the compiled IK (the
// firmware's solver, not a model of it) and writes one row per target.
//
//   armloop_ik --arm tsai7 --targets IN.csv --out OUT.csv [--seed none|net|net-s8]
//              [--net-only] [--tolerance M] [--max-iterations K] [--max-restarts R]
//              [--repeat K]
//
// IN.csv: header `x,y,z`, one target per line, metres. OUT.csv columns:
// q1..qN (rad), err_m, iters, status, time_us, restarts, net_seeded,
// reach_x, reach_y, reach_z (m, the end point at q). --net-only reports the
// seed net's guess (clamped into the limits) without refinement. --repeat K
// solves each target K times and reports the median time. Exit 2 on bad
// arguments or a bad CSV (the message names the file and line).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "armloop/ik/solver.hpp"

namespace {

using armloop::ik::Vec3;

struct Args {
  std::string arm = "tsai7";
  std::string targets, out;
  std::string seed = "none";
  bool net_only = false;
  armloop::ik::IkOptions options;
  int repeat = 1;
};

[[noreturn]] void fail(const std::string& msg) {
  std::cerr << "armloop_ik: " << msg << "\n";
  std::exit(2);
}

double parse_double(const std::string& flag, const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !std::isfinite(v)) fail(flag + ": expected a finite number, got '" + text + "'");
  return v;
}

int parse_int(const std::string& flag, const std::string& text) {
  char* end = nullptr;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || v < 0 || v > 1000000) fail(flag + ": expected an integer >= 0, got '" + text + "'");
  return static_cast<int>(v);
}

Args parse_args(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string f = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) fail(f + " needs a value");
      return argv[++i];
    };
    if (f == "--arm") a.arm = value();
    else if (f == "--targets") a.targets = value();
    else if (f == "--out") a.out = value();
    else if (f == "--seed") a.seed = value();
    else if (f == "--net-only") a.net_only = true;
    else if (f == "--tolerance") a.options.tolerance_m = parse_double(f, value());
    else if (f == "--max-iterations") a.options.max_iterations = parse_int(f, value());
    else if (f == "--max-restarts") a.options.max_restarts = parse_int(f, value());
    else if (f == "--repeat") a.repeat = std::max(1, parse_int(f, value()));
    else if (f == "--help" || f == "-h") {
      std::cout << "usage: armloop_ik --arm tsai7|twolink --targets IN.csv --out OUT.csv "
                   "[--seed none|net|net-s8] [--net-only] [--tolerance M] [--max-iterations K] "
                   "[--max-restarts R] [--repeat K]\n";
      std::exit(0);
    } else fail("unknown argument '" + f + "' (see --help)");
  }
  if (a.targets.empty() || a.out.empty()) fail("--targets and --out are required");
  return a;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

std::vector<Vec3> read_targets(const std::string& path) {
  std::ifstream in(path);
  if (!in) fail(path + ": cannot open");
  std::string line;
  if (!std::getline(in, line)) fail(path + ":1: empty file, expected the header x,y,z");
  {
    std::stringstream ss(line);
    std::string cell;
    std::vector<std::string> cells;
    while (std::getline(ss, cell, ',')) cells.push_back(trim(cell));
    if (cells != std::vector<std::string>{"x", "y", "z"}) fail(path + ":1: expected the header x,y,z, got '" + trim(line) + "'");
  }
  std::vector<Vec3> targets;
  int lineno = 1;
  while (std::getline(in, line)) {
    ++lineno;
    if (trim(line).empty()) continue;
    std::stringstream ss(line);
    std::string cell;
    std::vector<double> v;
    bool ok = true;
    while (std::getline(ss, cell, ',')) {
      const std::string t = trim(cell);
      char* end = nullptr;
      const double d = std::strtod(t.c_str(), &end);
      if (t.empty() || *end != '\0') ok = false;
      v.push_back(d);
    }
    if (!ok || v.size() != 3)
      fail(path + ":" + std::to_string(lineno) + ": expected 3 numbers x,y,z (metres), got '" + trim(line) + "'");
    targets.emplace_back(v[0], v[1], v[2]);
  }
  return targets;
}

template <int N>
int run(const Args& a, const armloop::ik::IkModel<N>& model) {
  using namespace armloop::ik;
  const std::vector<Vec3> targets = read_targets(a.targets);
  auto ws = make_workspace(model);
  std::FILE* out = std::fopen(a.out.c_str(), "w");
  if (out == nullptr) fail(a.out + ": cannot open for writing");
  for (int j = 0; j < N; ++j) std::fprintf(out, "q%d,", j + 1);
  std::fprintf(out, "err_m,iters,status,time_us,restarts,net_seeded,reach_x,reach_y,reach_z\n");
  IkResult<N> r;
  // Warm the caches and branch predictors before the first timed solve.
  for (int k = 0; k < 20 && !targets.empty(); ++k) solve(model, ws, targets[0], nullptr, r);
  std::vector<double> times(static_cast<std::size_t>(a.repeat));
  for (const Vec3& t : targets) {
    for (double& us : times) {
      const auto t0 = std::chrono::steady_clock::now();
      solve(model, ws, t, nullptr, r);
      const auto t1 = std::chrono::steady_clock::now();
      us = std::chrono::duration<double, std::micro>(t1 - t0).count();
    }
    std::nth_element(times.begin(), times.begin() + static_cast<long>(times.size() / 2), times.end());
    const double us = times[times.size() / 2];
    if (r.status == IkStatus::kInvalidInput) {
      for (int j = 0; j < N; ++j) std::fprintf(out, "nan,");
      std::fprintf(out, "inf,0,%s,%.3f,0,0,nan,nan,nan\n", to_string(r.status), us);
      continue;
    }
    for (int j = 0; j < N; ++j) std::fprintf(out, "%.17g,", r.q[j]);
    std::fprintf(out, "%.17g,%d,%s,%.3f,%d,%d,%.17g,%.17g,%.17g\n", r.err_m, r.iterations, to_string(r.status), us,
                 r.restarts, r.net_seeded ? 1 : 0, r.reached_m.x(), r.reached_m.y(), r.reached_m.z());
  }
  std::fclose(out);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace armloop::ik;
  Args a = parse_args(argc, argv);
  SeedKind kind{};
  if (!parse_seed_kind(a.seed, kind)) fail("--seed: none, net or net-s8, got '" + a.seed + "'");
  if (a.net_only) {
    if (kind == SeedKind::kNone) fail("--net-only needs --seed net or net-s8");
    a.options.max_iterations = 1;  // the seed's own FK evaluation, no step
    a.options.max_restarts = 0;
  }
  try {
    if (a.arm == "tsai7") {
      const auto model = make_tsai7_model(kind, a.options);
      if (kind != SeedKind::kNone && model.seed_net == nullptr)
        fail("--seed " + a.seed + ": this build has no tsai7 seed net (firmware/models/tsai7_ik_*.h missing)");
      return run<7>(a, model);
    }
    if (a.arm == "twolink") {
      if (kind != SeedKind::kNone) fail("--seed: the twolink arm has no seed net, use none");
      return run<2>(a, make_twolink_model(a.options));
    }
  } catch (const std::invalid_argument& e) {
    fail(e.what());
  }
  fail("--arm: tsai7 or twolink, got '" + a.arm + "'");
}

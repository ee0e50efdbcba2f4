#include "armloop/app/ik_server.hpp"

#include <cmath>
#include <lcm/lcm-cpp.hpp>
#include <limits>
#include <stdexcept>
#include <time.h>

#include "armloop/app/rt_clock.hpp"
#include "armloop/ik/solver.hpp"
#include "armloop_msgs/ik_request_t.hpp"
#include "armloop_msgs/ik_result_t.hpp"

namespace armloop::app {

// The wire's status numbers are the solver's enum; the compiler ties them.
using Result = armloop_msgs::ik_result_t;
using Request = armloop_msgs::ik_request_t;
static_assert(Result::STATUS_CONVERGED == static_cast<int8_t>(ik::IkStatus::kConverged));
static_assert(Result::STATUS_NOT_CONVERGED == static_cast<int8_t>(ik::IkStatus::kNotConverged));
static_assert(Result::STATUS_UNREACHABLE == static_cast<int8_t>(ik::IkStatus::kUnreachable));
static_assert(Result::STATUS_INVALID_INPUT == static_cast<int8_t>(ik::IkStatus::kInvalidInput));

struct IkServer::Arms {
  ik::IkModel<7> tsai7;
  ik::IkWorkspace<7> tsai7_ws;
  ik::IkModel<2> twolink;
  ik::IkWorkspace<2> twolink_ws;

  explicit Arms(bool use_seed_net)
      : tsai7(ik::make_tsai7_model(use_seed_net ? ik::SeedKind::kNetF32 : ik::SeedKind::kNone)),
        tsai7_ws(ik::make_workspace(tsai7)),
        twolink(ik::make_twolink_model()),
        twolink_ws(ik::make_workspace(twolink)) {}
};

namespace {

int64_t realtime_us() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000LL + ts.tv_nsec / 1000;
}

// An answer that says "invalid" and nothing else.
void mark_invalid(Result& out) {
  out.status = Result::STATUS_INVALID_INPUT;
  out.err_m = std::numeric_limits<double>::infinity();
  out.iterations = 0;
  out.restarts = 0;
  out.net_seeded = false;
}

// The request id of bytes that failed to decode, when they still start with
// ik_request_t's fingerprint and hold utime and request_id (big-endian, the
// LCM wire format): a truncated or corrupted request keeps its id.
bool salvage_request_id(const void* data, std::size_t size, int64_t& id) {
  if (size < 24) return false;
  const auto* b = static_cast<const uint8_t*>(data);
  const auto be64 = [b](std::size_t at) {
    uint64_t v = 0;
    for (std::size_t i = 0; i < 8; ++i) v = (v << 8) | b[at + i];
    return v;
  };
  if (be64(0) != static_cast<uint64_t>(Request::getHash())) return false;
  id = static_cast<int64_t>(be64(16));
  return true;
}

template <int N>
void solve_into(const ik::IkModel<N>& model, ik::IkWorkspace<N>& ws, const Request& req, Result& out,
                int64_t& solve_ns) {
  const ik::Vec3 target(req.target[0], req.target[1], N == 2 ? 0.0 : req.target[2]);
  Vec<N> seed = Vec<N>::Zero();
  for (int j = 0; j < N; ++j) seed(j) = req.seed_q[j];
  ik::IkResult<N> r;
  const int64_t t0 = monotonic_ns();
  ik::solve(model, ws, target, req.has_seed ? &seed : nullptr, r);
  solve_ns = monotonic_ns() - t0;
  out.status = static_cast<int8_t>(r.status);
  out.err_m = r.err_m;
  out.iterations = r.iterations;
  out.restarts = r.restarts;
  out.net_seeded = r.net_seeded;
  if (r.status == ik::IkStatus::kInvalidInput) return;  // q and reached untouched: zeros
  for (int j = 0; j < N; ++j) out.q[j] = r.q(j);
  for (int k = 0; k < 3; ++k) out.reached[k] = r.reached_m(k);
}

}  // namespace

IkServer::IkServer(const std::string& lcm_url, bool use_seed_net)
    : arms_(std::make_unique<Arms>(use_seed_net)) {
  lcm_ = std::make_unique<lcm::LCM>(lcm_url);
  if (!lcm_->good()) {
    throw std::runtime_error("IK server: LCM cannot open '" + lcm_url +
                             "' (is there a multicast route? see docs/conventions.md)");
  }
  // subscribeFunction for the same reason as the publisher's (GCC 12 UBSan).
  lcm_->subscribeFunction(
      kIkRequestChannel,
      +[](const lcm::ReceiveBuffer* rbuf, const std::string&, IkServer* self) { self->on_request(rbuf); },
      this);
}

IkServer::~IkServer() { stop(); }

const char* IkServer::tsai7_seed_name() const noexcept {
  return arms_->tsai7.seed_net != nullptr ? arms_->tsai7.seed_net->name : "none";
}

void IkServer::start() {
  // Set-up may throw: a second start would overwrite a joinable thread (std::terminate).
  if (thread_.joinable()) throw std::logic_error("IkServer::start: already running");
  running_.store(true);
  thread_ = std::thread([this] { run(); });
}

void IkServer::stop() {
  if (!thread_.joinable()) return;
  running_.store(false);
  thread_.join();
}

void IkServer::run() {
  while (running_.load(std::memory_order_relaxed)) lcm_->handleTimeout(20);
}

void IkServer::answer(const void* data, std::size_t size, Result& out) {
  counters_.requests.fetch_add(1, std::memory_order_relaxed);
  out = Result{};
  Request req;
  const bool decoded =
      size <= static_cast<std::size_t>(std::numeric_limits<int>::max()) &&
      req.decode(data, 0, static_cast<int>(size)) == static_cast<int>(size);  // no trailing bytes
  if (!decoded) {
    counters_.undecodable.fetch_add(1, std::memory_order_relaxed);
    counters_.invalid.fetch_add(1, std::memory_order_relaxed);
    out.request_id_known = salvage_request_id(data, size, out.request_id);
    mark_invalid(out);
    return;
  }
  out.request_id = req.request_id;
  out.request_id_known = true;
  out.arm = req.arm;
  const int n = req.arm == Request::ARM_TSAI7 ? 7 : (req.arm == Request::ARM_TWOLINK ? 2 : 0);
  out.n_joints = static_cast<int8_t>(n);
  // The solver checks the target and seed for NaN/Inf itself; the request's
  // shape is checked here, and all three target coordinates, also the z a
  // twolink solve ignores (planar arm): a NaN anywhere is a broken client.
  const bool target_finite =
      std::isfinite(req.target[0]) && std::isfinite(req.target[1]) && std::isfinite(req.target[2]);
  const bool shape_ok = n != 0 && target_finite &&
                        (req.n_joints == n || (req.n_joints == 0 && !req.has_seed));
  int64_t solve_ns = 0;
  if (!shape_ok) {
    if (n == 0) out.arm = 0;
    mark_invalid(out);
  } else if (n == 7) {
    solve_into(arms_->tsai7, arms_->tsai7_ws, req, out, solve_ns);
  } else {
    solve_into(arms_->twolink, arms_->twolink_ws, req, out, solve_ns);
  }
  out.solve_time_us = static_cast<float>(static_cast<double>(solve_ns) * 1e-3);
  uint64_t seen = counters_.max_solve_ns.load(std::memory_order_relaxed);
  if (static_cast<uint64_t>(solve_ns) > seen) counters_.max_solve_ns.store(static_cast<uint64_t>(solve_ns));
  switch (out.status) {
    case Result::STATUS_CONVERGED: counters_.converged.fetch_add(1, std::memory_order_relaxed); break;
    case Result::STATUS_NOT_CONVERGED: counters_.not_converged.fetch_add(1, std::memory_order_relaxed); break;
    case Result::STATUS_UNREACHABLE: counters_.unreachable.fetch_add(1, std::memory_order_relaxed); break;
    default: counters_.invalid.fetch_add(1, std::memory_order_relaxed); break;
  }
}

void IkServer::on_request(const lcm::ReceiveBuffer* rbuf) {
  Result out;
  answer(rbuf->data, rbuf->data_size, out);
  out.utime = realtime_us();
  lcm_->publish(kIkResultChannel, &out);
}

}  // namespace armloop::app

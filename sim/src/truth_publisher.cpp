#include "armloop/sim/truth_publisher.hpp"

#include <chrono>
#include <cstdio>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "armloop_msgs/sim_truth_t.hpp"

namespace armloop::sim {

struct TruthPublisher::Impl {
  explicit Impl(const std::string& url) : lcm(url) {
    msg.num_joints = kJoints;
    msg.q.resize(kJoints);
    msg.dq.resize(kJoints);
    msg.tau_applied.resize(kJoints);
    msg.tau_friction.resize(kJoints);
    msg.tau_disturbance.resize(kJoints);
    msg.axis_state.resize(kJoints);
    msg.axis_error.resize(kJoints);
    buffer.resize(static_cast<size_t>(msg.getEncodedSize()));  // fixed: num_joints never changes
  }
  lcm::LCM lcm;
  armloop_msgs::sim_truth_t msg;
  // LCM::publish(channel, msg) would allocate a buffer per call, and a
  // channel name beyond the short-string size per call too: keep both.
  std::vector<uint8_t> buffer;
  const std::string channel = kChannel;
};

std::unique_ptr<TruthPublisher> TruthPublisher::open(const std::string& lcm_url) {
  auto impl = std::make_unique<Impl>(lcm_url);
  if (!impl->lcm.good()) {
    std::fprintf(stderr, "armloop_sim: warning: LCM '%s' could not be created; not publishing %s\n",
                 lcm_url.c_str(), kChannel);
    return nullptr;
  }
  return std::unique_ptr<TruthPublisher>(new TruthPublisher(std::move(impl)));
}

TruthPublisher::TruthPublisher(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
TruthPublisher::~TruthPublisher() = default;

bool TruthPublisher::publish(const TruthSample& s) noexcept {
  armloop_msgs::sim_truth_t& m = impl_->msg;
  m.utime = std::chrono::duration_cast<std::chrono::microseconds>(
                std::chrono::system_clock::now().time_since_epoch())
                .count();
  m.step = s.step;
  m.sim_time_s = s.t_s;
  for (int j = 0; j < kJoints; ++j) {
    m.q[j] = s.q(j);
    m.dq[j] = s.dq(j);
    m.tau_applied[j] = s.torques.applied(j);
    m.tau_friction[j] = s.torques.friction(j);
    m.tau_disturbance[j] = s.torques.disturbance(j);
    m.axis_state[j] = static_cast<int8_t>(s.axis_state[j]);
    m.axis_error[j] = static_cast<int32_t>(s.axis_error[j]);
  }
  const int size = m.encode(impl_->buffer.data(), 0, static_cast<int>(impl_->buffer.size()));
  if (size < 0) return false;
  return impl_->lcm.publish(impl_->channel, impl_->buffer.data(), static_cast<unsigned>(size)) == 0;
}

}  // namespace armloop::sim

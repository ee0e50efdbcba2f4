// Set-up helpers shared by the socket backends: options that must succeed,
// and errors that name the bus, the failing call and errno's text.
#pragma once

#include <sys/socket.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string>

namespace armloop::io {

// Throws std::runtime_error("<bus>: <what>: <strerror(errno)>").
[[noreturn]] inline void throw_errno(const std::string& bus, const std::string& what) {
  throw std::runtime_error(bus + ": " + what + ": " + std::strerror(errno));
}

template <typename T>
void set_option(int fd, int level, int name, const T& value, const std::string& bus,
                const char* option_name) {
  if (::setsockopt(fd, level, name, &value, sizeof value) != 0) {
    throw_errno(bus, std::string("setsockopt(") + option_name + ")");
  }
}

// SO_RCVBUF is silently capped at net.core.rmem_max, too small for lockstep
// bursts; SO_RCVBUFFORCE lifts the cap where we may (CAP_NET_ADMIN).
inline void set_receive_buffer(int fd, int bytes, const std::string& bus) {
  if (::setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &bytes, sizeof bytes) == 0) return;
  set_option(fd, SOL_SOCKET, SO_RCVBUF, bytes, bus, "SO_RCVBUF");
}

}  // namespace armloop::io

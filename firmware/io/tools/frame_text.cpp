#include "frame_text.hpp"

#include <cstdio>
#include <stdexcept>

namespace armloop::probe {
namespace {

constexpr uint32_t kCanErrFlag = 0x20000000u;  // CAN_ERR_FLAG, as candump prints it

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

[[noreturn]] void bad_frame(const std::string& text, const std::string& why) {
  throw std::invalid_argument("frame '" + text + "': " + why +
                              " (expected 123#0011AA, 12345678#00, 123#R or 123#R8)");
}

uint32_t parse_id(const std::string& text, const std::string& digits) {
  if (digits.size() != 3 && digits.size() != 8) bad_frame(text, "the id needs 3 or 8 hex digits");
  uint32_t id = 0;
  for (char c : digits) {
    const int v = hex_value(c);
    if (v < 0) bad_frame(text, "'" + digits + "' is not a hex id");
    id = (id << 4) | static_cast<uint32_t>(v);
  }
  const uint32_t limit = digits.size() == 3 ? io::kCanSffMask : io::kCanEffMask;
  if (id > limit) bad_frame(text, "id out of range");
  return id;
}

}  // namespace

io::CanFrame parse_frame(const std::string& text) {
  const size_t hash = text.find('#');
  if (hash == std::string::npos) bad_frame(text, "missing '#'");
  io::CanFrame frame;
  const std::string id_digits = text.substr(0, hash);
  frame.id = parse_id(text, id_digits);
  frame.is_extended = id_digits.size() == 8;

  const std::string payload = text.substr(hash + 1);
  if (!payload.empty() && (payload[0] == 'R' || payload[0] == 'r')) {
    frame.is_remote = true;
    if (payload.size() > 2) bad_frame(text, "an RTR frame takes at most a one-digit DLC");
    if (payload.size() == 2) {
      const int dlc = hex_value(payload[1]);
      if (dlc < 0 || dlc > 8) bad_frame(text, "RTR DLC must be 0..8");
      frame.dlc = static_cast<uint8_t>(dlc);
    }
    return frame;
  }
  size_t i = 0;
  while (i < payload.size()) {
    if (payload[i] == '.') {
      ++i;
      continue;
    }
    if (i + 1 >= payload.size()) bad_frame(text, "odd number of hex digits");
    const int high = hex_value(payload[i]);
    const int low = hex_value(payload[i + 1]);
    if (high < 0 || low < 0) bad_frame(text, "data is not hex");
    if (frame.dlc == frame.data.size()) bad_frame(text, "more than 8 data bytes");
    frame.data[frame.dlc++] = static_cast<uint8_t>(high << 4 | low);
    i += 2;
  }
  return frame;
}

std::string format_frame(const io::CanFrame& frame) {
  char buffer[64];
  int n = 0;
  if (frame.is_error) {
    n = std::snprintf(buffer, sizeof buffer, "%08X#", frame.id | kCanErrFlag);
  } else if (frame.is_extended) {
    n = std::snprintf(buffer, sizeof buffer, "%08X#", frame.id);
  } else {
    n = std::snprintf(buffer, sizeof buffer, "%03X#", frame.id);
  }
  std::string out(buffer, static_cast<size_t>(n));
  if (frame.is_remote) {
    out += 'R';
    if (frame.dlc > 0) out += static_cast<char>('0' + frame.dlc);
    return out;
  }
  for (uint8_t i = 0; i < frame.dlc && i < frame.data.size(); ++i) {
    std::snprintf(buffer, sizeof buffer, "%02X", frame.data[i]);
    out += buffer;
  }
  return out;
}

}  // namespace armloop::probe

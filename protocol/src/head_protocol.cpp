#include "scanmesh/protocol/head_protocol.hpp"

#include <libdeflate.h>

#include <algorithm>
#include <cstring>

namespace scanmesh::head {

namespace {

void store_text(std::uint8_t* p, std::size_t capacity, const std::string& text) {
  // NUL padded, not NUL terminated: a field of exactly `capacity` characters has no terminator.
  std::copy_n(text.begin(), std::min(capacity, text.size()), p);
}

std::string load_text(const std::uint8_t* p, std::size_t capacity) {
  std::size_t n = 0;
  while (n < capacity && p[n] != 0) ++n;
  return std::string(reinterpret_cast<const char*>(p), n);
}

}  // namespace

const RequestInfo* find_request(std::uint8_t code) noexcept {
  for (const auto& r : requests) {
    if (static_cast<std::uint8_t>(r.code) == code) return &r;
  }
  return nullptr;
}

std::string_view to_string(Status status) noexcept {
  switch (status) {
    case Status::ok:
      return "ok";
    case Status::unknown_request:
      return "unknown request";
    case Status::bad_length:
      return "wrong data length";
    case Status::out_of_range:
      return "value out of range";
    case Status::in_use:
      return "in use by another host";
  }
  return "unknown status";
}

std::array<std::uint8_t, identity_length> encode_identity(const Identity& identity) {
  std::array<std::uint8_t, identity_length> b{};
  store_u16(&b[0], identity.protocol_version);
  store_u16(&b[2], identity.firmware_major);
  store_u16(&b[4], identity.firmware_minor);
  store_u16(&b[6], identity.sensor_width);
  store_u16(&b[8], identity.sensor_height);
  store_u16(&b[10], identity.max_frame_rate_dfps);
  store_text(&b[12], 16, identity.serial);
  store_text(&b[28], 20, identity.model);
  return b;
}

Identity decode_identity(std::span<const std::uint8_t, identity_length> b) {
  Identity id;
  id.protocol_version = load_u16(&b[0]);
  id.firmware_major = load_u16(&b[2]);
  id.firmware_minor = load_u16(&b[4]);
  id.sensor_width = load_u16(&b[6]);
  id.sensor_height = load_u16(&b[8]);
  id.max_frame_rate_dfps = load_u16(&b[10]);
  id.serial = load_text(&b[12], 16);
  id.model = load_text(&b[28], 20);
  return id;
}

std::array<std::uint8_t, status_length> encode_status(const DeviceStatus& s) {
  std::array<std::uint8_t, status_length> b{};
  store_u32(&b[0], s.flags);
  store_u32(&b[4], s.exposure_us);
  store_u32(&b[8], s.frames_sent);
  store_u32(&b[12], s.triggers_seen);
  store_u32(&b[16], s.frames_dropped);
  b[20] = static_cast<std::uint8_t>(s.last_error);
  b[21] = static_cast<std::uint8_t>(s.trigger_mode);
  store_u16(&b[22], s.gain_db10);
  b[24] = s.pixel_format;
  return b;
}

DeviceStatus decode_status(std::span<const std::uint8_t, status_length> b) {
  DeviceStatus s;
  s.flags = load_u32(&b[0]);
  s.exposure_us = load_u32(&b[4]);
  s.frames_sent = load_u32(&b[8]);
  s.triggers_seen = load_u32(&b[12]);
  s.frames_dropped = load_u32(&b[16]);
  s.last_error = static_cast<Status>(b[20]);
  s.trigger_mode = static_cast<TriggerMode>(b[21]);
  s.gain_db10 = load_u16(&b[22]);
  s.pixel_format = b[24];
  return s;
}

std::uint32_t frame_crc(std::span<const std::uint8_t> header_bytes, std::span<const std::uint8_t> payload) {
  std::uint32_t crc = libdeflate_crc32(0, header_bytes.data(), frame_crc_offset);
  return libdeflate_crc32(crc, payload.data(), payload.size());
}

std::uint32_t crc32_update(std::uint32_t crc, std::span<const std::uint8_t> bytes) {
  return libdeflate_crc32(crc, bytes.data(), bytes.size());
}

std::vector<std::uint8_t> encode_frame(const FrameHeader& h, std::span<const std::uint8_t> payload) {
  std::vector<std::uint8_t> out(frame_header_length + payload.size());
  std::uint8_t* p = out.data();
  store_u32(p + 0, frame_magic);
  store_u16(p + 4, frame_version);
  store_u16(p + 6, static_cast<std::uint16_t>(frame_header_length));
  store_u32(p + 8, h.frame_counter);
  store_u32(p + 12, h.trigger_counter);
  store_u32(p + 16, static_cast<std::uint32_t>(h.timestamp_us));
  store_u32(p + 20, static_cast<std::uint32_t>(h.timestamp_us >> 32));
  p[24] = h.laser_on ? 1 : 0;
  p[25] = h.pixel_format;
  store_u16(p + 26, h.gain_db10);
  store_u16(p + 28, h.width);
  store_u16(p + 30, h.height);
  store_u32(p + 32, static_cast<std::uint32_t>(payload.size()));
  store_u32(p + 36, static_cast<std::uint32_t>(h.turntable_counts));
  store_u32(p + 40, static_cast<std::uint32_t>(h.carriage_counts));
  store_u32(p + 44, h.exposure_us);
  if (!payload.empty()) std::memcpy(p + frame_header_length, payload.data(), payload.size());
  store_u32(p + frame_crc_offset, frame_crc(std::span(out.data(), frame_header_length), payload));
  return out;
}

HeaderProblem decode_frame_header(std::span<const std::uint8_t> bytes, FrameHeader& h) {
  if (bytes.size() < frame_header_length) return HeaderProblem::bad_header_length;
  const std::uint8_t* p = bytes.data();
  if (load_u32(p) != frame_magic) return HeaderProblem::bad_magic;
  if (load_u16(p + 4) != frame_version) return HeaderProblem::bad_version;
  if (load_u16(p + 6) != frame_header_length) return HeaderProblem::bad_header_length;
  h.frame_counter = load_u32(p + 8);
  h.trigger_counter = load_u32(p + 12);
  h.timestamp_us = std::uint64_t(load_u32(p + 16)) | (std::uint64_t(load_u32(p + 20)) << 32);
  h.laser_on = p[24] != 0;
  h.pixel_format = p[25];
  h.gain_db10 = load_u16(p + 26);
  h.width = load_u16(p + 28);
  h.height = load_u16(p + 30);
  h.payload_length = load_u32(p + 32);
  h.turntable_counts = static_cast<std::int32_t>(load_u32(p + 36));
  h.carriage_counts = static_cast<std::int32_t>(load_u32(p + 40));
  h.exposure_us = load_u32(p + 44);
  h.crc32 = load_u32(p + frame_crc_offset);
  const std::uint32_t pixel_bytes = bytes_per_pixel(h.pixel_format);
  if (pixel_bytes == 0) return HeaderProblem::bad_pixel_format;
  if (h.payload_length > max_payload_length ||
      std::uint64_t(h.width) * h.height * pixel_bytes != h.payload_length) {
    return HeaderProblem::bad_size;
  }
  return HeaderProblem::none;
}

std::vector<std::uint8_t> encode_message(const ControlMessage& m) {
  std::vector<std::uint8_t> out(message_header_length + m.payload.size());
  store_u32(&out[0], m.magic);
  out[4] = m.code;
  out[5] = static_cast<std::uint8_t>(m.status);
  store_u16(&out[6], m.sequence);
  store_u32(&out[8], static_cast<std::uint32_t>(m.payload.size()));
  std::copy(m.payload.begin(), m.payload.end(), out.begin() + message_header_length);
  return out;
}

bool decode_message_header(std::span<const std::uint8_t> bytes, ControlMessage& m,
                           std::uint32_t& payload_length) {
  if (bytes.size() < message_header_length) return false;
  m.magic = load_u32(&bytes[0]);
  if (m.magic != request_magic && m.magic != reply_magic) return false;
  m.code = bytes[4];
  m.status = static_cast<Status>(bytes[5]);
  m.sequence = load_u16(&bytes[6]);
  payload_length = load_u32(&bytes[8]);
  return payload_length <= max_message_payload;
}

}  // namespace scanmesh::head

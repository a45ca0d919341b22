#pragma once
// The sensor head's wire protocol as data: USB identity and endpoints, vendor control requests, the bulk
// frame header, and the same framing over TCP. One definition for the driver, the simulator and
// docs/protocol.md ("Sensor head (USB and TCP)"); a test checks that the document and these tables agree.
// All multi-byte fields are little-endian.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace scanmesh::head {

// --- USB identity ------------------------------------------------------------------------------------
/// pid.codes vendor id (open hardware VIDs); product id 0x5CA9 is the scanmesh sensor head.
inline constexpr std::uint16_t usb_vendor_id = 0x1209;
inline constexpr std::uint16_t usb_product_id = 0x5CA9;
inline constexpr std::uint8_t usb_interface = 0;            ///< vendor-specific class 0xFF
inline constexpr std::uint8_t usb_bulk_in_endpoint = 0x81;  ///< frames, device to host
inline constexpr std::uint16_t usb_bulk_max_packet = 512;   ///< high speed
inline constexpr std::uint8_t usb_request_type_in = 0xC1;   ///< vendor | interface | device-to-host
inline constexpr std::uint8_t usb_request_type_out = 0x41;  ///< vendor | interface | host-to-device

// --- Control requests --------------------------------------------------------------------------------
/// Vendor control requests (USB bRequest; over TCP the code byte of a request message).
enum class Request : std::uint8_t {
  get_identity = 0x01,
  set_exposure = 0x02,
  set_laser = 0x03,
  set_trigger_mode = 0x04,
  start_stream = 0x05,
  stop_stream = 0x06,
  get_status = 0x07,
  set_gain = 0x08,
  set_pixel_format = 0x09,
};

enum class Direction : std::uint8_t { in, out };

struct RequestInfo {
  Request code;
  std::string_view name;
  Direction direction;
  std::uint16_t length;  ///< data bytes (OUT: sent, IN: returned); wValue is always 0, wIndex the interface
};

inline constexpr std::size_t identity_length = 48;
inline constexpr std::size_t status_length = 28;

inline constexpr std::array<RequestInfo, 9> requests{{
    {Request::get_identity, "GET_IDENTITY", Direction::in, identity_length},
    {Request::set_exposure, "SET_EXPOSURE", Direction::out, 4},
    {Request::set_laser, "SET_LASER", Direction::out, 1},
    {Request::set_trigger_mode, "SET_TRIGGER_MODE", Direction::out, 1},
    {Request::start_stream, "START_STREAM", Direction::out, 0},
    {Request::stop_stream, "STOP_STREAM", Direction::out, 0},
    {Request::get_status, "GET_STATUS", Direction::in, status_length},
    {Request::set_gain, "SET_GAIN", Direction::out, 2},
    {Request::set_pixel_format, "SET_PIXEL_FORMAT", Direction::out, 1},
}};
/// The table entry of `code`, or nullptr for an unknown code.
const RequestInfo* find_request(std::uint8_t code) noexcept;

/// Result of a request (TCP reply status byte; over USB a refused request stalls and GET_STATUS reports
/// the code in last_error).
enum class Status : std::uint8_t {
  ok = 0,
  unknown_request = 1,
  bad_length = 2,
  out_of_range = 3,
  in_use = 4,  ///< TCP only: another host holds the head (the refusal message, see head_in_use_sequence)
};
std::string_view to_string(Status status) noexcept;

inline constexpr std::uint32_t exposure_min_us = 10;
inline constexpr std::uint32_t exposure_max_us = 100000;

/// Analogue gain in tenths of a dB (0 .. 24 dB).
inline constexpr std::uint16_t gain_max_db10 = 240;

/// free_run: the head exposes at its own frame rate. external: one exposure per trigger pulse.
/// external_strobed: one exposure per pulse, the laser emitting on the 1st, 3rd, ... pulse after
/// START_STREAM only, so
/// laser-on and laser-off frames alternate for ambient subtraction.
enum class TriggerMode : std::uint8_t { free_run = 0, external = 1, external_strobed = 2 };

/// GET_IDENTITY reply. Layout: 0 protocol_version u16, 2 firmware_major u16, 4 firmware_minor u16,
/// 6 sensor_width u16, 8 sensor_height u16, 10 max_frame_rate_dfps u16, 12 serial char[16], 28 model
/// char[20] (NUL padded).
struct Identity {
  std::uint16_t protocol_version = 1;
  std::uint16_t firmware_major = 0;
  std::uint16_t firmware_minor = 0;
  std::uint16_t sensor_width = 0;
  std::uint16_t sensor_height = 0;
  /// The fastest triggered frame rate, in tenths of a frame per second (300: 30 frames/s): a pulse that
  /// comes sooner after the last exposure is missed. 0: the head does not say.
  std::uint16_t max_frame_rate_dfps = 0;
  std::string serial;  ///< at most 16 bytes
  std::string model;   ///< at most 20 bytes
};
std::array<std::uint8_t, identity_length> encode_identity(const Identity& identity);
Identity decode_identity(std::span<const std::uint8_t, identity_length> bytes);

/// GET_STATUS reply. Layout: 0 flags u32, 4 exposure_us u32, 8 frames_sent u32, 12 triggers_seen u32,
/// 16 frames_dropped u32 (device side), 20 last_error u8 (Status), 21 trigger_mode u8, 22 gain_db10 u16,
/// 24 pixel_format u8 (of the frames the head sends next), 25..27 reserved.
struct DeviceStatus {
  static constexpr std::uint32_t streaming = 1u << 0;
  static constexpr std::uint32_t laser_requested = 1u << 1;
  static constexpr std::uint32_t laser_permitted = 1u << 2;
  static constexpr std::uint32_t laser_emitting = 1u << 3;
  static constexpr std::uint32_t external_trigger = 1u << 4;
  std::uint32_t flags = 0;
  std::uint32_t exposure_us = 0;
  std::uint32_t frames_sent = 0;
  std::uint32_t triggers_seen = 0;
  std::uint32_t frames_dropped = 0;
  Status last_error = Status::ok;
  TriggerMode trigger_mode = TriggerMode::free_run;
  std::uint16_t gain_db10 = 0;
  std::uint8_t pixel_format = 1;  ///< pixel_format_grey8
};
std::array<std::uint8_t, status_length> encode_status(const DeviceStatus& status);
DeviceStatus decode_status(std::span<const std::uint8_t, status_length> bytes);

// --- Frames (USB bulk IN and TCP) --------------------------------------------------------------------
inline constexpr std::uint32_t frame_magic = 0x46484D53;  ///< "SMHF" as bytes on the wire
inline constexpr std::uint16_t frame_version = 2;
inline constexpr std::size_t frame_header_length = 52;
/// Pixel formats (SET_PIXEL_FORMAT, the frame header's pixel_format): 8-bit grey, one byte per pixel (the
/// sensor's luminance; the profile frames); 8-bit RGB, three bytes per pixel in the order R, G, B (the
/// demosaiced colour of the texture frames). A head whose sensor has no colour refuses rgb8 as out of range.
inline constexpr std::uint8_t pixel_format_grey8 = 1;
inline constexpr std::uint8_t pixel_format_rgb8 = 2;
/// Bytes per pixel of a format; 0 for a format this protocol does not define.
constexpr std::uint32_t bytes_per_pixel(std::uint8_t format) noexcept {
  return format == pixel_format_grey8 ? 1u : format == pixel_format_rgb8 ? 3u : 0u;
}
/// Largest payload a client accepts (4096 x 4096 RGB); larger lengths are treated as corruption.
inline constexpr std::uint32_t max_payload_length = 4096u * 4096u * 3u;

struct FieldInfo {
  std::string_view name;
  std::uint16_t offset;
  std::uint16_t size;
};
/// The frame header, field by field. The CRC-32 (zlib/IEEE) covers header bytes [0, 48) followed by the
/// payload.
inline constexpr std::array<FieldInfo, 16> frame_header_fields{{
    {"magic", 0, 4},
    {"version", 4, 2},
    {"header_length", 6, 2},
    {"frame_counter", 8, 4},
    {"trigger_counter", 12, 4},
    {"timestamp_us", 16, 8},
    {"laser_state", 24, 1},
    {"pixel_format", 25, 1},
    {"gain_db10", 26, 2},
    {"width", 28, 2},
    {"height", 30, 2},
    {"payload_length", 32, 4},
    {"turntable_counts", 36, 4},
    {"carriage_counts", 40, 4},
    {"exposure_us", 44, 4},
    {"crc32", 48, 4},
}};
inline constexpr std::size_t frame_crc_offset = 48;

struct FrameHeader {
  std::uint32_t frame_counter = 0;
  std::uint32_t trigger_counter = 0;
  std::uint64_t timestamp_us = 0;  ///< device clock since power-up
  bool laser_on = false;           ///< whether the laser emitted during this exposure
  std::uint8_t pixel_format = pixel_format_grey8;
  std::uint16_t gain_db10 = 0;  ///< analogue gain of the exposure, tenths of a dB
  /// The axes' encoder counts latched with the exposure: at the trigger pulse (external modes), at the
  /// start of the exposure (free run). Signed, as the controller's actual_position registers.
  std::int32_t turntable_counts = 0;
  std::int32_t carriage_counts = 0;
  std::uint32_t exposure_us = 0;  ///< the exposure time of this frame
  std::uint16_t width = 0;
  std::uint16_t height = 0;
  std::uint32_t payload_length = 0;
  std::uint32_t crc32 = 0;
};

/// The bytes of a whole frame: header (with payload_length and CRC computed) followed by `payload`.
std::vector<std::uint8_t> encode_frame(const FrameHeader& header, std::span<const std::uint8_t> payload);

/// Why a header was rejected.
enum class HeaderProblem { none, bad_magic, bad_version, bad_header_length, bad_pixel_format, bad_size };
/// Decodes the fixed header at the start of `bytes` (at least frame_header_length bytes); checks magic,
/// version, length, pixel format and width x height x bytes_per_pixel == payload_length <=
/// max_payload_length.
HeaderProblem decode_frame_header(std::span<const std::uint8_t> bytes, FrameHeader& header);
/// CRC-32 over header bytes [0, 36) and the payload.
std::uint32_t frame_crc(std::span<const std::uint8_t> header_bytes, std::span<const std::uint8_t> payload);
/// The CRC-32 of frame_crc carried on over `bytes`, for a frame checked as it arrives: start from 0, feed
/// header bytes [0, 48), then the payload in pieces.
std::uint32_t crc32_update(std::uint32_t crc, std::span<const std::uint8_t> bytes);

// --- TCP control messages ----------------------------------------------------------------------------
/// Over TCP the frames above and control messages share one socket. A control message is a 12-byte
/// header (magic u32, code u8, status u8, sequence u16, payload_length u32) and its payload. The host
/// sends requests ("SMHQ"); the head answers each with a reply ("SMHR") carrying the same code and sequence,
/// queued after any frame already being sent.
inline constexpr std::uint32_t request_magic = 0x51484D53;  ///< "SMHQ"
inline constexpr std::uint32_t reply_magic = 0x52484D53;    ///< "SMHR"
inline constexpr std::size_t message_header_length = 12;
inline constexpr std::size_t max_message_payload = 256;
inline constexpr std::uint16_t tcp_default_port = 7600;

struct ControlMessage {
  std::uint32_t magic = request_magic;
  std::uint8_t code = 0;
  Status status = Status::ok;
  std::uint16_t sequence = 0;
  std::vector<std::uint8_t> payload;
};
std::vector<std::uint8_t> encode_message(const ControlMessage& message);
/// A head that already serves a host answers a second connection with one reply of code 0, this sequence
/// and status in_use, whose data is the holder's address as text ("192.168.1.20:40412"), and closes it.
inline constexpr std::uint16_t head_in_use_sequence = 0;
/// Decodes a message header; false when the magic is neither request nor reply or the payload is longer
/// than max_message_payload. `payload_length` receives the announced length.
bool decode_message_header(std::span<const std::uint8_t> bytes, ControlMessage& message,
                           std::uint32_t& payload_length);

// --- little-endian helpers -----------------------------------------------------------------------------
inline std::uint16_t load_u16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
inline std::uint32_t load_u32(const std::uint8_t* p) noexcept {
  return std::uint32_t(p[0]) | (std::uint32_t(p[1]) << 8) | (std::uint32_t(p[2]) << 16) |
         (std::uint32_t(p[3]) << 24);
}
inline void store_u16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
inline void store_u32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}

}  // namespace scanmesh::head

#include "scanmesh/acquisition/scan_journal.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <span>

#include "scanmesh/base/error.hpp"
#include "scanmesh/base/section_file.hpp"

namespace scanmesh::acquisition {

namespace {

static_assert(std::endian::native == std::endian::little,
              "the journal is written little-endian as in memory");

constexpr char kMagic[8] = {'S', 'M', 'J', 'R', 'N', 'L', '0', '1'};
constexpr std::uint32_t kRecordMagic = 0x524a4d53;  // "SMJR"
// A texture view of a monochrome head (kTexture) or of a colour one (kTextureColour, R, G, B per pixel).
// A profile's points are kept as their image row and point (kProfilePoints; the cylindrical coordinates
// follow from the point); journals written before it have them in full (kProfile), and still resume.
constexpr std::uint8_t kHeader = 0, kProfile = 1, kTexture = 2, kTextureColour = 3, kProfilePoints = 4;
/// No record holds more than a 4096 x 4096 colour frame, or 16 x 4096 points.
constexpr std::uint32_t kMaxPayload = 4096u * 4096u * 3u + 64;
constexpr std::size_t kFullPointBytes = 4 + 6 * 8, kPointBytes = 4 + 3 * 8;

template <class T>
void put(std::vector<std::uint8_t>& out, T value) {
  const auto* p = reinterpret_cast<const std::uint8_t*>(&value);
  out.insert(out.end(), p, p + sizeof(T));
}

/// Reads values from a record's payload; every read is bounds-checked.
class Reader {
 public:
  explicit Reader(std::span<const std::uint8_t> bytes) : bytes_(bytes) {}
  template <class T>
  bool get(T& value) {
    if (bytes_.size() - at_ < sizeof(T)) return false;
    std::memcpy(&value, bytes_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return true;
  }
  std::size_t left() const noexcept { return bytes_.size() - at_; }
  std::span<const std::uint8_t> rest() const noexcept { return bytes_.subspan(at_); }

 private:
  std::span<const std::uint8_t> bytes_;
  std::size_t at_ = 0;
};

nlohmann::json header_json(const JournalHeader& h) {
  const ScanPlan& p = h.plan;
  return {{"format", "scanmesh-scan-journal"},
          {"version", 1},
          {"device", h.device},
          {"calibration", h.calibration},
          {"plan",
           {{"n_angle", p.n_angle},
            {"n_height", p.n_height},
            {"height_origin_mm", p.height_origin_mm},
            {"height_step_mm", p.height_step_mm},
            {"carriage_mm", p.carriage_mm},
            {"texture_views", p.texture_views},
            {"exposure_us", p.exposure_us},
            {"texture_exposure_us", p.texture_exposure_us},
            {"gain_db", p.gain_db}}}};
}

JournalHeader header_of(const std::string& text, const std::filesystem::path& path) {
  try {
    const nlohmann::json j = nlohmann::json::parse(text);
    if (j.at("format") != "scanmesh-scan-journal") throw FileError(path, "is not a scan journal");
    if (j.at("version").get<int>() != 1)
      throw FileError(path, fmt::format("is a scan journal of version {}, which this scanmesh does not read",
                                        j.at("version").dump()));
    JournalHeader h;
    h.device = j.at("device").get<std::string>();
    h.calibration = j.at("calibration").get<std::string>();
    const nlohmann::json& p = j.at("plan");
    h.plan.n_angle = p.at("n_angle").get<int>();
    h.plan.n_height = p.at("n_height").get<int>();
    h.plan.height_origin_mm = p.at("height_origin_mm").get<double>();
    h.plan.height_step_mm = p.at("height_step_mm").get<double>();
    h.plan.carriage_mm = p.at("carriage_mm").get<std::vector<double>>();
    h.plan.texture_views = p.at("texture_views").get<int>();
    h.plan.exposure_us = p.at("exposure_us").get<std::uint32_t>();
    h.plan.texture_exposure_us = p.at("texture_exposure_us").get<std::uint32_t>();
    h.plan.gain_db = p.at("gain_db").get<double>();
    if (h.plan.n_angle < 3 || h.plan.n_angle > ScanGrid::kMaxSize || h.plan.n_height < 2 ||
        h.plan.n_height > ScanGrid::kMaxSize || h.plan.carriage_mm.size() > 64)
      throw FileError(path, "the journal's plan is out of range");
    return h;
  } catch (const nlohmann::json::exception& e) {
    throw FileError(path, std::string("the journal's header is damaged: ") + e.what());
  }
}

/// Whether everything from `at` to the end of the file is zero bytes (the stream is left at its end).
bool only_zeros_follow(std::ifstream& in, std::uint64_t at) {
  in.clear();
  in.seekg(std::streamoff(at));
  char c = 0;
  while (in.get(c))
    if (c != 0) return false;
  return true;
}

/// Whether a whole record (its magic, a length within the file and a matching CRC) starts anywhere after
/// `from`: a record cut short by a crash is the file's last, so one that is followed by a whole record had
/// its length damaged in the middle of the journal.
bool whole_record_after(std::ifstream& in, std::uint64_t from, std::uint64_t size) {
  if (size <= from) return false;
  std::vector<std::uint8_t> rest(std::size_t(size - from));
  in.clear();
  in.seekg(std::streamoff(from));
  in.read(reinterpret_cast<char*>(rest.data()), std::streamsize(rest.size()));
  rest.resize(std::size_t(std::max<std::streamsize>(in.gcount(), 0)));
  for (std::size_t at = 0; at + 13 <= rest.size(); ++at) {
    std::uint32_t magic = 0, length = 0;
    std::memcpy(&magic, rest.data() + at, 4);
    if (magic != kRecordMagic) continue;
    std::memcpy(&length, rest.data() + at + 5, 4);
    if (length > kMaxPayload || at + 13 + std::size_t(length) > rest.size()) continue;
    std::uint32_t crc = 0;
    std::memcpy(&crc, rest.data() + at + 9 + length, 4);
    if (crc == crc32_of(std::span(rest).subspan(at, 9 + std::size_t(length)))) return true;
  }
  return false;
}

[[noreturn]] void damaged(const std::filesystem::path& path, std::size_t records, std::uint64_t at,
                          std::uint64_t size) {
  if (records == 0)
    throw FileError(path, "the journal's header is damaged: remove the journal to scan again");
  throw FileError(path, fmt::format("the record after the first {} (at byte {}) is damaged and {} more bytes "
                                    "follow it: the journal is not whole, and nothing of it was changed. "
                                    "Move it aside to keep it; a scan without it starts over",
                                    records, at, size > at ? size - at : 0));
}

}  // namespace

std::filesystem::path journal_path(const std::filesystem::path& scan) {
  return std::filesystem::path(scan.string() + ".journal");
}

JournalContents read_journal(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(path, "cannot be read");
  char magic[8] = {};
  in.read(magic, 8);
  if (in.gcount() != 8 || std::memcmp(magic, kMagic, 8) != 0)
    throw FileError(path, "is not a scan journal: remove it (or move it aside) to scan again");
  JournalContents out;
  out.valid_bytes = 8;
  std::size_t records = 0;
  std::error_code size_error;
  const auto file_size = std::uint64_t(std::filesystem::file_size(path, size_error));
  bool have_header = false;
  std::vector<std::uint8_t> record;
  for (;;) {
    // magic u32, kind u8, length u32, payload, crc u32 over all before it
    std::uint8_t head[9];
    in.read(reinterpret_cast<char*>(head), 9);
    if (in.gcount() == 0) break;
    if (in.gcount() != 9) {
      out.torn = true;
      break;
    }
    std::uint32_t record_magic = 0, length = 0;
    std::memcpy(&record_magic, head, 4);
    std::memcpy(&length, head + 5, 4);
    if (record_magic != kRecordMagic || length > kMaxPayload) {
      // A crash leaves a short record, or zeros where the file grew before its data arrived; anything
      // else is damage in the middle, and what follows it must not be cut off unseen.
      if (!only_zeros_follow(in, out.valid_bytes)) damaged(path, records, out.valid_bytes, file_size);
      out.torn = true;
      break;
    }
    record.assign(head, head + 9);
    record.resize(9 + std::size_t(length) + 4);
    in.read(reinterpret_cast<char*>(record.data() + 9), std::streamsize(length) + 4);
    if (in.gcount() != std::streamsize(length) + 4) {
      // Cut short by the end of the file: a crash's torn tail, unless whole records follow its header.
      if (whole_record_after(in, out.valid_bytes + 9, file_size))
        damaged(path, records, out.valid_bytes, file_size);
      out.torn = true;
      break;
    }
    std::uint32_t crc = 0;
    std::memcpy(&crc, record.data() + 9 + length, 4);
    if (crc != crc32_of(std::span(record).first(9 + length))) {
      // A record whose last pages never reached the disk reads as zeros up to the end of the file.
      if (!only_zeros_follow(in, out.valid_bytes + record.size()))
        damaged(path, records, out.valid_bytes, file_size);
      out.torn = true;
      break;
    }
    const std::uint8_t kind = head[4];
    Reader r(std::span<const std::uint8_t>(record).subspan(9, length));
    if (!have_header) {
      if (kind != kHeader)
        throw FileError(path,
                        "the journal's first record is not its header: remove the journal to scan again");
      out.header = header_of(std::string(record.begin() + 9, record.begin() + 9 + length), path);
      have_header = true;
    } else if (kind == kProfile || kind == kProfilePoints) {
      CapturedProfile p;
      std::int32_t pass = 0, index = 0;
      std::uint32_t count = 0;
      const std::size_t point_bytes = kind == kProfile ? kFullPointBytes : kPointBytes;
      if (!r.get(pass) || !r.get(index) || !r.get(p.turntable_rad) || !r.get(p.carriage_mm) ||
          !r.get(count) || r.left() != std::size_t(count) * point_bytes)
        damaged(path, records, out.valid_bytes, file_size);  // whole by its CRC, yet not a profile
      p.pass = pass, p.index = index;
      p.points.resize(count);
      for (ProfilePoint& q : p.points) {
        if (kind == kProfile) {
          (void)(r.get(q.row) && r.get(q.angle_rad) && r.get(q.z_mm) && r.get(q.r_mm) && r.get(q.point.x()) &&
                 r.get(q.point.y()) && r.get(q.point.z()));
        } else {
          std::int32_t row = 0;
          Eigen::Vector3d at;
          (void)(r.get(row) && r.get(at.x()) && r.get(at.y()) && r.get(at.z()));
          q = profile_point(row, at);
        }
      }
      out.profiles.push_back(std::move(p));
    } else if (kind == kTexture || kind == kTextureColour) {
      TextureView v;
      v.channels = kind == kTexture ? 1 : 3;
      std::int32_t pass = 0, index = 0, width = 0, height = 0;
      if (!r.get(pass) || !r.get(index) || !r.get(v.turntable_rad) || !r.get(v.carriage_mm) ||
          !r.get(width) || !r.get(height) || width <= 0 || height <= 0 ||
          r.left() != std::size_t(width) * std::size_t(height) * std::size_t(v.channels))
        damaged(path, records, out.valid_bytes, file_size);
      v.pass = pass, v.index = index, v.width = width, v.height = height;
      const auto rest = r.rest();
      v.pixels.assign(rest.begin(), rest.end());
      out.views.push_back(std::move(v));
    } else {
      damaged(path, records, out.valid_bytes, file_size);  // a kind this version does not write
    }
    out.valid_bytes += record.size();
    ++records;
  }
  if (!have_header)
    throw FileError(path, "the journal's header is damaged or cut short: remove the journal to scan again");
  return out;
}

JournalWriter::JournalWriter(std::filesystem::path path, int fd) : path_(std::move(path)), fd_(fd) {}

JournalWriter::JournalWriter(JournalWriter&& o) noexcept
    : path_(std::move(o.path_)), fd_(std::exchange(o.fd_, -1)), unsynced_(o.unsynced_) {}

JournalWriter& JournalWriter::operator=(JournalWriter&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    path_ = std::move(o.path_);
    fd_ = std::exchange(o.fd_, -1);
    unsynced_ = o.unsynced_;
  }
  return *this;
}

JournalWriter::~JournalWriter() {
  if (fd_ >= 0) {
    ::fdatasync(fd_);
    ::close(fd_);
  }
}

JournalWriter JournalWriter::create(const std::filesystem::path& path, const JournalHeader& header) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw FileError(path, std::string("cannot be written: ") + std::strerror(errno));
  JournalWriter w(path, fd);
  if (::write(fd, kMagic, 8) != 8)
    throw FileError(path, std::string("cannot be written: ") + std::strerror(errno));
  const std::string text = header_json(header).dump();
  w.write_record(kHeader, std::vector<std::uint8_t>(text.begin(), text.end()));
  w.flush();
  return w;
}

JournalWriter JournalWriter::resume(const std::filesystem::path& path, const JournalContents& contents) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd < 0) throw FileError(path, std::string("cannot be written: ") + std::strerror(errno));
  JournalWriter w(path, fd);
  if (::ftruncate(fd, off_t(contents.valid_bytes)) != 0 || ::lseek(fd, 0, SEEK_END) < 0)
    throw FileError(path, std::string("cannot be continued: ") + std::strerror(errno));
  return w;
}

void JournalWriter::write_record(std::uint8_t kind, const std::vector<std::uint8_t>& payload) {
  std::vector<std::uint8_t> record;
  record.reserve(payload.size() + 13);
  put(record, kRecordMagic);
  put(record, kind);
  put(record, std::uint32_t(payload.size()));
  record.insert(record.end(), payload.begin(), payload.end());
  put(record, crc32_of(record));
  std::size_t done = 0;
  while (done < record.size()) {
    const ssize_t n = ::write(fd_, record.data() + done, record.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw FileError(path_, std::string("cannot be written: ") + std::strerror(errno));
    done += std::size_t(n);
  }
  if (++unsynced_ >= 32) flush();
}

void JournalWriter::append(const CapturedProfile& p) {
  std::vector<std::uint8_t> payload;
  payload.reserve(28 + p.points.size() * kPointBytes);
  put(payload, std::int32_t(p.pass));
  put(payload, std::int32_t(p.index));
  put(payload, p.turntable_rad);
  put(payload, p.carriage_mm);
  put(payload, std::uint32_t(p.points.size()));
  for (const ProfilePoint& q : p.points) {
    put(payload, std::int32_t(q.row));
    put(payload, q.point.x());
    put(payload, q.point.y());
    put(payload, q.point.z());
  }
  write_record(kProfilePoints, payload);
}

void JournalWriter::append(const TextureView& v) {
  std::vector<std::uint8_t> payload;
  payload.reserve(32 + v.pixels.size());
  put(payload, std::int32_t(v.pass));
  put(payload, std::int32_t(v.index));
  put(payload, v.turntable_rad);
  put(payload, v.carriage_mm);
  put(payload, std::int32_t(v.width));
  put(payload, std::int32_t(v.height));
  payload.insert(payload.end(), v.pixels.begin(), v.pixels.end());
  write_record(v.channels == 3 ? kTextureColour : kTexture, payload);
}

void JournalWriter::flush() {
  if (fd_ >= 0 && ::fdatasync(fd_) != 0)
    throw FileError(path_, std::string("cannot be written to the disk: ") + std::strerror(errno));
  unsynced_ = 0;
}

}  // namespace scanmesh::acquisition

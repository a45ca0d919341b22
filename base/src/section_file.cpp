#include "scanmesh/base/section_file.hpp"

#include <zlib.h>

#include <fmt/format.h>

#include <algorithm>

#include "scanmesh/base/byte_io.hpp"
#include "scanmesh/base/error.hpp"

namespace scanmesh {

std::uint32_t crc32_of(std::span<const std::uint8_t> bytes) {
  return crc32_continue(std::uint32_t(crc32(0L, Z_NULL, 0)), bytes);
}

std::uint32_t crc32_continue(std::uint32_t start, std::span<const std::uint8_t> bytes) {
  uLong crc = start;
  const std::uint8_t* data = bytes.data();
  std::size_t n = bytes.size();
  while (n > 0) {  // zlib takes uInt lengths
    const uInt chunk = uInt(std::min<std::size_t>(n, 1u << 30));
    crc = crc32(crc, data, chunk);
    data += chunk;
    n -= chunk;
  }
  return std::uint32_t(crc);
}

SectionWriter::SectionWriter(const FileSignature& signature, std::uint32_t version, std::string_view header,
                             std::size_t reserve_bytes)
    : out_(signature.begin(), signature.end()) {
  out_.reserve(16 + header.size() + 4 + reserve_bytes + 64);
  detail::put_u32le(out_, version);
  detail::put_u32le(out_, std::uint32_t(header.size()));
  out_.insert(out_.end(), header.begin(), header.end());
  detail::put_u32le(out_, crc32_of({reinterpret_cast<const std::uint8_t*>(header.data()), header.size()}));
}

void SectionWriter::add(std::string_view tag, std::span<const std::uint8_t> data) {
  if (finished_) throw ArgumentError("SectionWriter: section added after finish()");
  if (tag.size() != 4 || tag == "END ")
    throw ArgumentError(fmt::format("SectionWriter: \"{}\" is not a section tag", tag));
  out_.insert(out_.end(), tag.begin(), tag.end());
  detail::put_u64le(out_, data.size());
  out_.insert(out_.end(), data.begin(), data.end());
  detail::put_u32le(out_, crc32_of(data));
}

std::vector<std::uint8_t> SectionWriter::finish() {
  if (!finished_) {
    const std::string_view end = "END ";
    out_.insert(out_.end(), end.begin(), end.end());
    detail::put_u64le(out_, 0);
    detail::put_u32le(out_, crc32_of({}));
    finished_ = true;
  }
  return std::move(out_);
}

SectionReader::SectionReader(std::span<const std::uint8_t> bytes, const std::filesystem::path& source)
    : bytes_(bytes), source_(source) {}

const std::uint8_t* SectionReader::take(std::uint64_t n, const char* what) {
  if (n > bytes_.size() - pos_) {
    throw FileError(source_, fmt::format("truncated: {} needs {} bytes at offset {} but only {} remain", what,
                                         n, pos_, bytes_.size() - pos_));
  }
  const std::uint8_t* p = bytes_.data() + pos_;
  pos_ += std::size_t(n);
  return p;
}

std::uint32_t SectionReader::open(const FileSignature& signature, std::string_view what_file,
                                  std::span<const std::uint32_t> supported) {
  const std::uint8_t* magic = take(8, "the signature");
  if (!std::equal(signature.begin(), signature.end(), magic))
    throw FileError(source_, fmt::format("not {} (signature missing)", what_file));
  const std::uint32_t version = detail::get_u32le(take(4, "the format version"));
  if (std::find(supported.begin(), supported.end(), version) == supported.end()) {
    std::string known;
    for (const std::uint32_t v : supported) known += (known.empty() ? "" : ", ") + std::to_string(v);
    throw FileError(source_, fmt::format("format version {} is not supported (this build reads version {})",
                                         version, known));
  }
  return version;
}

std::string_view SectionReader::header(std::uint32_t max_bytes) {
  const std::uint32_t hlen = detail::get_u32le(take(4, "the header length"));
  if (hlen > max_bytes)
    throw FileError(source_, fmt::format("header length {} exceeds the {} byte limit", hlen, max_bytes));
  const std::uint8_t* hbytes = take(hlen, "the header");
  if (detail::get_u32le(take(4, "the header checksum")) != crc32_of({hbytes, hlen}))
    throw FileError(source_, "header checksum mismatch (file corrupt)");
  return {reinterpret_cast<const char*>(hbytes), hlen};
}

FileSection SectionReader::next_section() {
  FileSection s;
  s.offset = pos_;
  const std::uint8_t* tagp = take(4, "a section tag");
  s.tag.assign(reinterpret_cast<const char*>(tagp), 4);
  const std::uint64_t len = detail::get_u64le(take(8, "a section length"));
  if (len > remaining()) {
    throw FileError(source_,
                    fmt::format("truncated: section \"{}\" at offset {} declares {} bytes but only {} remain",
                                s.tag, s.offset, len, remaining()));
  }
  s.data = {take(len, "a section"), std::size_t(len)};
  const std::uint32_t crc = detail::get_u32le(take(4, "a section checksum"));
  if (crc != crc32_of(s.data)) {
    throw FileError(source_, fmt::format("section \"{}\" at offset {}: checksum mismatch (file corrupt)",
                                         s.tag, s.offset));
  }
  return s;
}

void SectionReader::expect_end() const {
  if (remaining() != 0)
    throw FileError(source_, fmt::format("{} unexpected bytes after the END section", remaining()));
}

}  // namespace scanmesh

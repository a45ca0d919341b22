#pragma once
// The binary container of the product's own files (.scan, mesh.state; docs/formats.md): an 8-byte
// signature, a u32 format version, a JSON header (u32 length, the bytes, their CRC-32), then sections --
// a 4-byte tag, a u64 length, the bytes and their CRC-32 -- ending with the empty section "END ". All
// integers little-endian. Upper-case tags are sections a reader must know; lower-case ones are optional
// and skipped by readers that do not know them, so later writers can add to a format.
#include <array>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace scanmesh {

/// zlib's CRC-32 of `bytes` (any length), and of more bytes after ones whose CRC is `crc`.
std::uint32_t crc32_of(std::span<const std::uint8_t> bytes);
std::uint32_t crc32_continue(std::uint32_t crc, std::span<const std::uint8_t> bytes);

using FileSignature = std::array<std::uint8_t, 8>;

/// Builds a file in memory: the signature, version and header first, then add() per section, then
/// finish(). Not thread-safe; one writer per file.
class SectionWriter {
 public:
  SectionWriter(const FileSignature& signature, std::uint32_t version, std::string_view header_json,
                std::size_t reserve_bytes = 0);
  /// Appends section `tag` (exactly 4 characters). Throws ArgumentError for another tag length, "END ",
  /// or a call after finish().
  void add(std::string_view tag, std::span<const std::uint8_t> data);
  /// Appends "END " and hands over the bytes; the writer is empty afterwards.
  std::vector<std::uint8_t> finish();

 private:
  std::vector<std::uint8_t> out_;
  bool finished_ = false;
};

/// One section as read: its tag, where it starts in the file, and its bytes (a view into the input).
struct FileSection {
  std::string tag;
  std::size_t offset = 0;
  std::span<const std::uint8_t> data;
  bool optional() const noexcept { return !tag.empty() && tag[0] >= 'a' && tag[0] <= 'z'; }
};

/// Reads a file built by SectionWriter from a byte view that must outlive the reader and what it returns.
/// Every problem is a FileError naming `source` and what was wrong where: the signature (`what_file`
/// names the format, e.g. "a .scan file"), an unsupported version, a truncation with its offset, a header
/// or section checksum. Reads only what it is asked for, in file order.
class SectionReader {
 public:
  SectionReader(std::span<const std::uint8_t> bytes, const std::filesystem::path& source);
  /// Checks the signature and the version (`supported` must contain it) and returns the version.
  std::uint32_t open(const FileSignature& signature, std::string_view what_file,
                     std::span<const std::uint32_t> supported);
  /// The header's bytes, checksum checked, at most `max_bytes`.
  std::string_view header(std::uint32_t max_bytes);
  /// The next section; "END " is returned like any other (check the tag). Checksum checked.
  FileSection next_section();
  /// Bytes left after what was read.
  std::size_t remaining() const noexcept { return bytes_.size() - pos_; }
  /// Throws FileError when bytes are left after the END section.
  void expect_end() const;
  const std::filesystem::path& source() const noexcept { return source_; }

 private:
  const std::uint8_t* take(std::uint64_t n, const char* what);

  std::span<const std::uint8_t> bytes_;
  std::filesystem::path source_;
  std::size_t pos_ = 0;
};

}  // namespace scanmesh

#pragma once
// The scan's journal: every profile and texture view appended as it is captured, so that a scan stopped by
// a fault, a cancel or a crash is completed by `scan --resume` instead of started again. One file beside
// the scan (FILE.scan.journal), a header naming what the scan is (its plan, device and calibration) and
// then one record per frame, each with its own CRC: a record torn by a crash is where reading stops.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "scanmesh/acquisition/scan_grid_builder.hpp"

namespace scanmesh::acquisition {

/// What a journal belongs to: a resumed scan must be this same scan.
struct JournalHeader {
  ScanPlan plan;
  std::string device, calibration;  ///< the head's identity; the calibration's device and time
};

struct JournalContents {
  JournalHeader header;
  std::vector<CapturedProfile> profiles;
  std::vector<TextureView> views;
  std::uint64_t valid_bytes = 0;  ///< where the last whole record ends
  bool torn = false;              ///< bytes after it were not a whole record (a crash while writing)
};

/// The journal of the scan written to `scan`.
std::filesystem::path journal_path(const std::filesystem::path& scan);

/// Reads a journal. Throws FileError naming the file for one that is not a scan journal, of a later
/// version, or whose header is damaged; records after the first damaged one are left out (`torn`).
/// Bounded: no record may claim more than a camera frame's bytes.
JournalContents read_journal(const std::filesystem::path& path);

/// Appends to a journal. Records reach the disk (fdatasync) every 32 records and at every flush(): a crash
/// loses at most those since.
class JournalWriter {
 public:
  /// A new journal with `header` (an existing file is replaced). Throws FileError.
  static JournalWriter create(const std::filesystem::path& path, const JournalHeader& header);
  /// Continues the journal `contents` was read from, cutting off a torn tail first. Throws FileError.
  static JournalWriter resume(const std::filesystem::path& path, const JournalContents& contents);
  JournalWriter(JournalWriter&&) noexcept;
  JournalWriter& operator=(JournalWriter&&) noexcept;
  ~JournalWriter();  ///< flushes, best effort

  void append(const CapturedProfile& profile);
  void append(const TextureView& view);
  void flush();

 private:
  JournalWriter(std::filesystem::path path, int fd);
  void write_record(std::uint8_t kind, const std::vector<std::uint8_t>& payload);
  std::filesystem::path path_;
  int fd_ = -1;
  int unsynced_ = 0;
};

}  // namespace scanmesh::acquisition

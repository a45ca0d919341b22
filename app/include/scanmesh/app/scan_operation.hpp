#pragma once
// The scan (DESIGN §2, §5) as the CLI and the web server run it on a ScannerSession: the calibration and
// the machine checked, both axes homed, one turn with the laser per carriage pass (a profile at each of
// the grid's 512 angles, triggered by the controller's position compare), one turn without it for the
// texture, then the profiles resampled to the cylindrical grid and saved.
#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "scanmesh/acquisition/calibration_file.hpp"
#include "scanmesh/acquisition/scan_grid_builder.hpp"
#include "scanmesh/app/scanner_session.hpp"
#include "scanmesh/base/progress.hpp"

namespace scanmesh::app {

struct ScanRequest {
  std::filesystem::path output;       ///< the .scan written (atomically) at the end
  std::filesystem::path calibration;  ///< the calibration file (scanmesh calibrate all)
  /// The device configuration file the session was opened from, if any: a calibration older than it is
  /// refused, since the configuration may name another machine.
  std::filesystem::path device_config;
  /// The grid and the light; its carriage passes are planned from the calibration when empty.
  acquisition::ScanPlan plan;
  std::string notes;  ///< kept in the scan's metadata
  /// Complete the scan whose journal (journal_path(output)) an interruption left, with its plan; without
  /// it, an existing journal is refused rather than overwritten.
  bool resume = false;
  /// What an interrupted scan tells the operator to do; empty: "scanmesh scan -o OUTPUT --resume
  /// completes it". A caller that does not resume (a calibration's validation) says its own.
  std::string after_interruption;
};

/// One turn as it ran (a retaken turn is one more).
struct TurnTiming {
  int pass = 0;
  bool laser = true;           ///< a profile turn; else a texture turn
  int frames = 0;              ///< frames received in the turn
  double degrees_per_s = 0;    ///< the turntable's commanded speed
  double exposure_span_s = 0;  ///< first to last exposure, by the head's clock (the machine's time)
  double wall_s = 0;           ///< from the turn's start to its last frame received
};

struct ScanResult {
  std::filesystem::path output;
  acquisition::ScanPlan plan;  ///< as run, with its passes
  acquisition::GridReport grid;
  std::size_t frames = 0;                               ///< camera frames received
  std::size_t resumed_profiles = 0, resumed_views = 0;  ///< taken from the journal of an earlier run
  /// Turns taken again for frames lost on the way (dropped, or corrupt), and why.
  int retakes = 0;
  std::vector<std::string> retake_reasons;
  std::size_t rows_found = 0;  ///< stripe centres triangulated
  double capture_s = 0, build_ms = 0, save_ms = 0;
  std::string device, calibration;
  /// The camera's fastest frames as the head states them (or as assumed when it does not), which bounds
  /// the profile turns' speed.
  double frame_rate = 0;
  std::vector<TurnTiming> turns;
  /// Whether this run's texture turns were taken in colour (the head's sensor has it) or in grey; empty
  /// when it took none (all came from the journal).
  std::optional<bool> colour_texture;
};

/// The head's identity as a calibration file keeps it: "MODEL SERIAL".
std::string head_identity_text(const head::Identity& identity);

/// Checks that `file` (read from `source`) can be used with the head `identity`: it has every stage, it
/// belongs to this head, and it is not older than the device configuration `device_config` (when given).
/// Throws ArgumentError saying what is wrong and what to do.
void check_calibration_for(const acquisition::CalibrationFile& file, const std::filesystem::path& source,
                           const head::Identity& identity, const std::filesystem::path& device_config);

/// Runs the scan. Progress: one stage per turn, advanced per frame ("profile 300 of 512, pass 1 of 2").
/// Cancelling ends the scan at the next frame with the laser off and both axes stopped (Cancelled).
/// Throws ArgumentError for a missing, foreign or stale calibration or an unsafe machine (e-stop, door),
/// DeviceError when a device fails (after the laser was switched off and the axes stopped), FileError
/// when the output cannot be written.
ScanResult run_scan(ScannerSession& session, const ScanRequest& request, Progress& progress);

}  // namespace scanmesh::app

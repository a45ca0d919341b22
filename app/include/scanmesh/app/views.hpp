#pragma once
// One JSON view per result, shared by every `--json` of the CLI and by the REST API: the same keys
// wherever a result is shown.
#include <nlohmann/json_fwd.hpp>

#include <vector>

#include "scanmesh/app/acquisition_operations.hpp"
#include "scanmesh/app/calibration_operation.hpp"
#include "scanmesh/app/device_operations.hpp"
#include "scanmesh/app/operations.hpp"
#include "scanmesh/app/scan_operation.hpp"
#include "scanmesh/app/scanner_session.hpp"
#include "scanmesh/sim/figure.hpp"

namespace scanmesh::app {

nlohmann::json to_json(const ScanInfo& info);
nlohmann::json to_json(const ConvertResult& result);
nlohmann::json to_json(const IdealScanResult& result);
nlohmann::json to_json(const std::vector<sim::FigureInfo>& figures);
/// Regions, segments, endpoints and diagnostics (docs/regions.md).
nlohmann::json to_json(const RegionsResult& result);
/// The files written, the counts, and the summary as mesh.json holds it.
nlohmann::json to_json(const MeshResult& result);
nlohmann::json to_json(const RemeshResult& result);
/// mesh.json's summary (the keys of docs/formats.md).
nlohmann::json to_json(const ReportResult& result);
nlohmann::json to_json(const ExportResult& result);
nlohmann::json to_json(const ScannerStatus& status);
nlohmann::json to_json(const drivers::AxisStatus& axis);
nlohmann::json to_json(const DeviceCheck& check);
nlohmann::json to_json(const DemoResult& result);
/// The stripe per row: `rows` holds {"y", "status", "x" (found rows), "peak", "width"}.
nlohmann::json to_json(const PeaksResult& result);
/// The camera, the residuals, each view and the verdict with its reasons.
nlohmann::json to_json(const IntrinsicsResult& result);
/// Every stage the run reached (the camera first), the verdict, the file and the pictures.
nlohmann::json to_json(const ScannerCalibrationResult& result);
/// The plan as run, the grid's valid and void cells, the timings.
nlohmann::json to_json(const ScanResult& result);
/// Each reference's fit against its certified radius, and the verdict.
nlohmann::json to_json(const ValidationResult& result);

}  // namespace scanmesh::app

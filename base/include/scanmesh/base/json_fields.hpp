#pragma once
// Strict reading of the project's JSON files (line sets, mesh jobs): every problem is a FileError naming the
// file and the JSON location, unknown keys are refused. Include only from .cpp files that parse JSON.
#include <fmt/format.h>

#include <filesystem>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "scanmesh/base/error.hpp"

namespace scanmesh::json_fields {

/// Throws FileError "<src>: <where>: <problem>" (or without `where` at the top level).
[[noreturn]] inline void fail(const std::filesystem::path& src, const std::string& where,
                              const std::string& problem) {
  throw FileError(src, where.empty() ? problem : where + ": " + problem);
}

/// Parses `text` as one JSON object. Throws FileError "not valid JSON (byte N)", "not usable JSON (...)" or
/// "the top level must be a JSON object", naming `src`.
inline nlohmann::json parse_object(std::string_view text, const std::filesystem::path& src) {
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(text.begin(), text.end());
  } catch (const nlohmann::json::parse_error& e) {
    fail(src, "", fmt::format("not valid JSON (byte {})", e.byte));
  } catch (const nlohmann::json::exception& e) {
    fail(src, "", fmt::format("not usable JSON ({})", e.what()));
  }
  if (!doc.is_object()) fail(src, "", "the top level must be a JSON object");
  return doc;
}

/// Refuses any key of `obj` that is not in `known`.
inline void reject_unknown_keys(const nlohmann::json& obj, std::initializer_list<std::string_view> known,
                                const std::filesystem::path& src, const std::string& where) {
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    bool ok = false;
    for (auto k : known) ok = ok || it.key() == k;
    if (!ok) fail(src, where, fmt::format("unknown key \"{}\"", it.key()));
  }
}

/// The member `key` of `obj`, or a FileError saying it is missing.
inline const nlohmann::json& member(const nlohmann::json& obj, const char* key,
                                    const std::filesystem::path& src, const std::string& where) {
  auto it = obj.find(key);
  if (it == obj.end()) fail(src, where, fmt::format("missing key \"{}\"", key));
  return *it;
}

}  // namespace scanmesh::json_fields

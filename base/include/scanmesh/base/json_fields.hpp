#pragma once
// Strict reading of the project's JSON files (line sets, mesh jobs): every problem is a FileError naming the
// file and the JSON location, unknown keys are refused. Include only from .cpp files that parse JSON.
#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "scanmesh/base/error.hpp"

namespace scanmesh::json_fields {

/// Throws FileError "<src>: <where>: <problem>" (or without `where` at the top level).
[[noreturn]] inline void fail(const std::filesystem::path& src, const std::string& where,
                              const std::string& problem) {
  throw FileError(src, where.empty() ? problem : where + ": " + problem);
}

/// Parses `text` as one JSON object. Throws FileError "not valid JSON (byte N)", "not valid JSON: the
/// number X at byte N is out of range", "not usable JSON (...)", "key \"K\" given twice in one object" or
/// "the top level must be a JSON object", naming `src`.
inline nlohmann::json parse_object(std::string_view text, const std::filesystem::path& src) {
  nlohmann::json doc;
  // The library keeps the last of two equal keys without a word; a file that says one thing twice is
  // more likely a mistake than a wish, so the parser's callback watches the keys of every open object.
  std::vector<std::vector<std::string>> open_keys;
  const auto watch_keys = [&](int, nlohmann::json::parse_event_t event, nlohmann::json& parsed) {
    using Event = nlohmann::json::parse_event_t;
    if (event == Event::object_start) {
      open_keys.emplace_back();
    } else if (event == Event::object_end && !open_keys.empty()) {
      open_keys.pop_back();
    } else if (event == Event::key && !open_keys.empty()) {
      auto& keys = open_keys.back();
      const auto& key = parsed.get_ref<const std::string&>();
      if (std::find(keys.begin(), keys.end(), key) != keys.end())
        fail(src, "", fmt::format("key \"{}\" given twice in one object", key));
      keys.push_back(key);
    }
    return true;
  };
  try {
    doc = nlohmann::json::parse(text.begin(), text.end(), watch_keys);
  } catch (const nlohmann::json::parse_error& e) {
    fail(src, "", fmt::format("not valid JSON (byte {})", e.byte));
  } catch (const nlohmann::json::out_of_range& e) {
    // A number past a double's range (1e400): the library names the number but not where it is, so it is
    // looked up in the text: the first place it stands as a whole token outside a string.
    const std::string_view what = e.what();
    const auto close = what.rfind('\'');
    const auto open = close == std::string_view::npos ? close : what.rfind('\'', close - 1);
    if (e.id == 406 && open != std::string_view::npos && close > open + 1) {
      const std::string_view number = what.substr(open + 1, close - open - 1);
      const auto is_number_char = [](char c) {
        return (c >= '0' && c <= '9') || c == '-' || c == '+' || c == '.' || c == 'e' || c == 'E';
      };
      bool in_string = false;
      for (std::size_t at = 0; at < text.size(); ++at) {
        const char c = text[at];
        if (in_string) {
          if (c == '\\')
            ++at;
          else if (c == '"')
            in_string = false;
          continue;
        }
        if (c == '"') {
          in_string = true;
          continue;
        }
        if (text.substr(at, number.size()) == number && (at == 0 || !is_number_char(text[at - 1])) &&
            (at + number.size() == text.size() || !is_number_char(text[at + number.size()]))) {
          fail(src, "",
               fmt::format("not valid JSON: the number {} at byte {} is out of range", number, at + 1));
        }
      }
      fail(src, "", fmt::format("not valid JSON: the number {} is out of range", number));
    }
    fail(src, "", fmt::format("not usable JSON ({})", e.what()));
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

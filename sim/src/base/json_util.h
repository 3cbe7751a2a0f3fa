#pragma once

// Checked access to JSON documents: every failure names the file and the key path.

#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "sim/base/error.h"

namespace tra::sim::json_util {

/// Reads and parses a JSON file; throws InputError "<what> '<path>': ..." if unreadable or malformed.
inline nlohmann::json read_file(const std::filesystem::path& path, const std::string& what) {
  std::ifstream in(path);
  if (!in) throw InputError(what + " '" + path.string() + "': cannot open file");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(what + " '" + path.string() + "': malformed JSON: " + e.what());
  }
}

/// The member `key` of `object`, required to exist and to have the JSON type of T.
template <typename T>
T require(const nlohmann::json& object, const std::string& key, const std::string& context) {
  if (!object.is_object()) throw InputError(context + ": expected an object");
  auto it = object.find(key);
  if (it == object.end()) throw InputError(context + ": missing key '" + key + "'");
  try {
    return it->get<T>();
  } catch (const nlohmann::json::exception&) {
    throw InputError(context + ": key '" + key + "' has the wrong type (" +
                     std::string(it->type_name()) + ")");
  }
}

/// The member `key` of `object` converted to T, or `fallback` when absent.
template <typename T>
T optional(const nlohmann::json& object, const std::string& key, T fallback,
           const std::string& context) {
  if (!object.contains(key)) return fallback;
  return require<T>(object, key, context);
}

}  // namespace tra::sim::json_util

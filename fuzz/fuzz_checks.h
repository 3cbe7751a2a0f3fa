#pragma once
// What every target checks of the text the station sends back (station/utf8.h): an answer or
// event built from a client's or a server's bytes must serialise (json_text, never throwing) to
// valid UTF-8 that parses back as JSON, and the excerpts and quotes messages are built from must
// be valid UTF-8 of the promised length. Each broken promise is an abort(), which libFuzzer
// reports as a crash: a finding.

#include <cstddef>
#include <cstdlib>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "base/utf8.h"

namespace tra::fuzz {

using nlohmann::json;

/// json_text(value), checked: valid UTF-8 that parses back (as the client would parse it).
inline json check_json_text(const json& value) {
  const std::string text = station::json_text(value);
  if (station::valid_utf8(text) != text) std::abort();
  json back = json::parse(text, nullptr, false);
  if (back.is_discarded()) std::abort();
  return back;
}

/// `{"error": message}` as an HTTP handler answers it; a message that is valid UTF-8 comes back
/// unchanged.
inline void check_error_answer(const std::string& message) {
  const json back = check_json_text({{"error", message}});
  if (!back.is_object() || !back.contains("error") || !back["error"].is_string()) std::abort();
  if (station::valid_utf8(message) == message && back["error"].get<std::string>() != message) std::abort();
}

/// An error event as the server and the session send it to a viewer (command: its type or null).
inline void check_error_event(const std::string& message, const json& command) {
  const json back = check_json_text({{"type", "error"}, {"message", message}, {"command", command}});
  if (!back.is_object() || !back["message"].is_string() || back["type"] != "error") std::abort();
}

/// valid_utf8 agrees with nlohmann's own check (its strict dump() throws type_error 316 on
/// exactly the strings that are not UTF-8), its output is valid, and the excerpts and quotes
/// of `bytes` are valid UTF-8 of the promised size, cut before a character in valid text.
inline void check_utf8(std::string_view bytes) {
  const std::string fixed = station::valid_utf8(bytes);
  const bool valid = fixed == bytes;
  bool nlohmann_valid = true;
  try {
    (void)json(std::string(bytes)).dump();
  } catch (const json::type_error&) {
    nlohmann_valid = false;
  }
  if (valid != nlohmann_valid) std::abort();
  if (station::valid_utf8(fixed) != fixed) std::abort();
  for (const std::size_t max : {std::size_t{0}, std::size_t{1}, std::size_t{3}, std::size_t{64},
                                std::size_t{80}, std::size_t{200}}) {
    const std::string excerpt = station::utf8_excerpt(bytes, max);
    if (station::valid_utf8(excerpt) != excerpt) std::abort();
    if (bytes.size() <= max) {
      if (excerpt != fixed) std::abort();
    } else {
      // each byte kept may become one U+FFFD (3 bytes), and "..." follows a cut
      if (excerpt.size() > 3 * max + 3 || !excerpt.ends_with("...")) std::abort();
      if (valid) {
        // well-formed text is cut before a character, at most 3 bytes short of the limit
        const std::string_view kept = std::string_view(excerpt).substr(0, excerpt.size() - 3);
        if (kept.size() > max || kept.size() + 3 < max || bytes.substr(0, kept.size()) != kept) std::abort();
      }
    }
    const std::string quoted = station::quoted_text(bytes, max);
    if (quoted.size() != excerpt.size() + 2 || quoted.front() != '\'' || quoted.back() != '\'') std::abort();
  }
  if (station::shown(bytes) != station::utf8_excerpt(bytes, 200)) std::abort();
}

}  // namespace tra::fuzz

#pragma once
// Text from clients is any bytes. Every message built from it and every JSON text the station
// sends goes through these, so that a byte that is not UTF-8, or a cut inside a character, can
// never make serialising an answer throw (nlohmann's dump() does, by default).

#include <cstddef>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace tra::station {

/// `text` with each byte that does not begin a well-formed UTF-8 sequence (stray continuation
/// bytes, truncated or overlong sequences, surrogates, code points past U+10FFFF) replaced by
/// U+FFFD; well-formed text comes back unchanged.
std::string valid_utf8(std::string_view text);

/// valid_utf8 of at most the first `max_bytes` of `text`, cut before a character rather than
/// inside one, with "..." appended when anything was cut.
std::string utf8_excerpt(std::string_view text, std::size_t max_bytes);

/// `text` as a message shows what a client sent: utf8_excerpt of at most `max_bytes`, in single
/// quotes.
std::string quoted_text(std::string_view text, std::size_t max_bytes = 80);
/// utf8_excerpt of at most 200 bytes, unquoted (a request target, say).
inline std::string shown(std::string_view text) { return utf8_excerpt(text, 200); }

/// `value` as compact JSON text, with any invalid UTF-8 in its strings replaced by U+FFFD rather
/// than thrown on.
std::string json_text(const nlohmann::json& value);

}  // namespace tra::station

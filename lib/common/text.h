// Small text parsers the layers share: fields, lists and numbers.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace at {

// Whitespace-separated fields of a line.
std::vector<std::string_view> splitWhitespace(std::string_view line);
// The non-empty items of a `separator`-separated list ("a,,b" -> a, b).
std::vector<std::string> splitList(std::string_view text, char separator = ',');
// Parses a finite number (no NaN/inf); returns false when the text is not one.
bool parseFiniteDouble(std::string_view text, double& value);

}  // namespace at

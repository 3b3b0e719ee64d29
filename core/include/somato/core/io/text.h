// somato/core/io/text.h -- small locale-independent text helpers shared by core, plugin and
// the somato program: trimming, ASCII case, splitting, and the number formats of somato's
// files and messages.
//
// Internal helper: public only so that the three layers share one copy. It is not part of the
// modelling API and may change without notice.
//
// Number formats (each reads back exactly where it says so; none depends on the C locale):
//   shortestNumber(v)         the shortest text that reads back to v ("0.1", "-1", "1e-09")
//   significantNumber(v, n)   n significant digits, exactly printf("%.*g", n, v); fewer
//                             digits for messages
//   exactNumber(v)            significantNumber(v, 17): reads back to v
//   roundTripNumber(v)        the first of 15, 16, 17 significant digits ("%.*g") that
//                             reads back to v
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace somato::text {

/// Space, tab, line feed, carriage return, vertical tab, form feed (isspace in the C locale).
inline constexpr std::string_view kWhitespace = " \t\r\n\v\f";

/// `s` without leading and trailing characters from `chars` (a view into `s`).
std::string_view trim(std::string_view s, std::string_view chars = kWhitespace);

/// ASCII lower / upper case (other bytes unchanged).
std::string lower(std::string_view s);
std::string upper(std::string_view s);

/// Every field between separators, empty ones included: "a,,b" -> {a, "", b}, "" -> {""},
/// "a," -> {a, ""} (n separators give n + 1 fields).
std::vector<std::string> split(std::string_view s, char sep);

/// The non-empty fields between separators: "a,,b," -> {a, b}, "" -> {}.
std::vector<std::string> splitNonEmpty(std::string_view s, char sep);

/// The runs of characters not in `chars` (views into `s`): "  a \t b " -> {a, b}.
std::vector<std::string_view> splitWhitespace(std::string_view s,
                                              std::string_view chars = kWhitespace);

/// The shortest text that reads back as the same double ("0.1", "-1", "1e-09", "inf", "nan").
std::string shortestNumber(double v);

/// `digits` significant digits (1..17 and more), as printf("%.*g", digits, v) in the C locale.
std::string significantNumber(double v, int digits);

/// 17 significant digits, printf("%.17g"): reads back as the same double.
inline std::string exactNumber(double v) { return significantNumber(v, 17); }

/// Appends significantNumber(v, digits) to `out` (no temporary string).
void appendSignificant(std::string& out, double v, int digits);

/// The fewest of 15, 16 or 17 significant digits ("%.*g") that read back as v.
std::string roundTripNumber(double v);

/// `s` as XML 1.0 text or attribute value: & < > " ' as entities; control characters other
/// than tab (not allowed in XML 1.0) dropped.
std::string xmlEscape(std::string_view s);

}  // namespace somato::text

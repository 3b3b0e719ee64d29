// Text helpers (somato/core/io/text.h).
#include <somato/core/io/text.h>

#include <charconv>
#include <system_error>

namespace somato::text {

std::string_view trim(std::string_view s, std::string_view chars) {
  const auto b = s.find_first_not_of(chars);
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(chars);
  return s.substr(b, e - b + 1);
}

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out)
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  return out;
}

std::string upper(std::string_view s) {
  std::string out(s);
  for (char& c : out)
    if (c >= 'a' && c <= 'z') c = static_cast<char>(c - 'a' + 'A');
  return out;
}

std::vector<std::string> split(std::string_view s, char sep) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (true) {
    const std::size_t j = s.find(sep, i);
    out.emplace_back(s.substr(i, j == std::string_view::npos ? j : j - i));
    if (j == std::string_view::npos) return out;
    i = j + 1;
  }
}

std::vector<std::string> splitNonEmpty(std::string_view s, char sep) {
  std::vector<std::string> out;
  for (std::string& f : split(s, sep))
    if (!f.empty()) out.push_back(std::move(f));
  return out;
}

std::vector<std::string_view> splitWhitespace(std::string_view s, std::string_view chars) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < s.size()) {
    i = s.find_first_not_of(chars, i);
    if (i == std::string_view::npos) break;
    std::size_t j = s.find_first_of(chars, i);
    if (j == std::string_view::npos) j = s.size();
    out.push_back(s.substr(i, j - i));
    i = j;
  }
  return out;
}

std::string shortestNumber(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

void appendSignificant(std::string& out, double v, int digits) {
  char buf[400];  // "%.*g" never needs more than digits + 8 characters; digits <= 390 fits
  const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, digits);
  out.append(buf, r.ptr);
}

std::string significantNumber(double v, int digits) {
  std::string out;
  appendSignificant(out, v, digits);
  return out;
}

std::string roundTripNumber(double v) {
  std::string text;
  for (int digits = 15; digits <= 17; ++digits) {
    text = significantNumber(v, digits);
    double back = 0;
    const auto r = std::from_chars(text.data(), text.data() + text.size(), back);
    if (r.ec == std::errc() && back == v) break;
  }
  return text;
}

std::string xmlEscape(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        if (static_cast<unsigned char>(c) >= 0x20 || c == '\t') out += c;
    }
  }
  return out;
}

}  // namespace somato::text

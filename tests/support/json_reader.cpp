// The strict JSON reader of the tests (json_reader.h).
#include "json_reader.h"

#include <cctype>
#include <cstdlib>
#include <stdexcept>

namespace somato::test {

namespace {

struct Reader {
  const std::string& s;
  std::size_t i = 0;

  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error("JSON: " + what + " at offset " + std::to_string(i));
  }
  void ws() {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t' || s[i] == '\n' || s[i] == '\r')) ++i;
  }
  bool eat(char c) {
    ws();
    if (i < s.size() && s[i] == c) {
      ++i;
      return true;
    }
    return false;
  }
  void expect(char c) {
    if (!eat(c)) fail(std::string("expected '") + c + "'");
  }
  void literal(const char* word) {
    for (const char* p = word; *p; ++p, ++i)
      if (i >= s.size() || s[i] != *p) fail(std::string("bad literal, expected ") + word);
  }
  std::string str() {
    expect('"');
    std::string out;
    while (true) {
      if (i >= s.size()) fail("unterminated string");
      const char c = s[i++];
      if (c == '"') return out;
      if (static_cast<unsigned char>(c) < 0x20) fail("control character in a string");
      if (c != '\\') {
        out += c;
        continue;
      }
      if (i >= s.size()) fail("bad escape");
      const char e = s[i++];
      switch (e) {
        case '"':
          out += '"';
          break;
        case '\\':
          out += '\\';
          break;
        case '/':
          out += '/';
          break;
        case 'b':
          out += '\b';
          break;
        case 'f':
          out += '\f';
          break;
        case 'n':
          out += '\n';
          break;
        case 'r':
          out += '\r';
          break;
        case 't':
          out += '\t';
          break;
        case 'u': {
          if (i + 4 > s.size()) fail("bad \\u escape");
          const unsigned long code = std::strtoul(s.substr(i, 4).c_str(), nullptr, 16);
          i += 4;
          if (code < 0x80)
            out += static_cast<char>(code);
          else
            out += '?';  // tests do not need other code points
          break;
        }
        default:
          fail("bad escape");
      }
    }
  }
  double number() {
    const std::size_t start = i;
    if (i < s.size() && s[i] == '-') ++i;
    if (i >= s.size() || !std::isdigit(static_cast<unsigned char>(s[i]))) fail("bad number");
    if (s[i] == '0')
      ++i;
    else
      while (i < s.size() && std::isdigit(static_cast<unsigned char>(s[i]))) ++i;
    if (i < s.size() && s[i] == '.') {
      ++i;
      if (i >= s.size() || !std::isdigit(static_cast<unsigned char>(s[i]))) fail("bad fraction");
      while (i < s.size() && std::isdigit(static_cast<unsigned char>(s[i]))) ++i;
    }
    if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
      ++i;
      if (i < s.size() && (s[i] == '+' || s[i] == '-')) ++i;
      if (i >= s.size() || !std::isdigit(static_cast<unsigned char>(s[i]))) fail("bad exponent");
      while (i < s.size() && std::isdigit(static_cast<unsigned char>(s[i]))) ++i;
    }
    return std::strtod(s.substr(start, i - start).c_str(), nullptr);
  }
  JsonValue value() {
    ws();
    if (i >= s.size()) fail("unexpected end");
    JsonValue v;
    const char c = s[i];
    if (c == '{') {
      ++i;
      v.type = JsonValue::Type::Object;
      if (eat('}')) return v;
      do {
        ws();
        const std::string k = str();
        expect(':');
        if (v.object.count(k)) fail("duplicate key '" + k + "'");
        v.object[k] = value();
      } while (eat(','));
      expect('}');
    } else if (c == '[') {
      ++i;
      v.type = JsonValue::Type::Array;
      if (eat(']')) return v;
      do v.array.push_back(value());
      while (eat(','));
      expect(']');
    } else if (c == '"') {
      v.type = JsonValue::Type::String;
      v.string = str();
    } else if (c == 't' || c == 'f') {
      v.type = JsonValue::Type::Bool;
      v.boolean = c == 't';
      literal(v.boolean ? "true" : "false");
    } else if (c == 'n') {
      literal("null");
    } else {
      v.type = JsonValue::Type::Number;
      v.number = number();
    }
    return v;
  }
};

}  // namespace

const JsonValue& JsonValue::at(const std::string& key) const {
  if (type != Type::Object)
    throw std::runtime_error("JSON: not an object (looking for '" + key + "')");
  const auto it = object.find(key);
  if (it == object.end()) throw std::runtime_error("JSON: no member '" + key + "'");
  return it->second;
}

JsonValue parseJson(const std::string& text) {
  Reader r{text};
  JsonValue v = r.value();
  r.ws();
  if (r.i != text.size()) r.fail("text after the document");
  return v;
}

}  // namespace somato::test

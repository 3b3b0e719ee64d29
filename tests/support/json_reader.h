// json_reader.h -- a strict JSON reader for tests (RFC 8259): parses a document into a tree
// and throws std::runtime_error with the offset of the first syntax error. Tests use it to check
// that somato's JSON files parse and hold what they should.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

namespace somato::test {

struct JsonValue {
  enum class Type { Null, Bool, Number, String, Array, Object };
  Type type = Type::Null;
  bool boolean = false;
  double number = 0;
  std::string string;
  std::vector<JsonValue> array;
  std::map<std::string, JsonValue> object;  ///< duplicate keys are a parse error
  /// Member `key` of an object; throws std::runtime_error if absent or not an object.
  const JsonValue& at(const std::string& key) const;
  bool has(const std::string& key) const { return type == Type::Object && object.count(key); }
};

/// Parses a whole document (one value, whitespace around it).
JsonValue parseJson(const std::string& text);

}  // namespace somato::test

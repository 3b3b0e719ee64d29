// somato/core/io/json.h -- a small JSON writer (RFC 8259) for result summaries.
//
// Values are written as they are given, objects and arrays nested with a two-space indent.
// Numbers use roundTripNumber (core/io/text.h: reads back exactly, locale-independent). JSON
// has no NaN or infinity: a non-finite number is written as null (the summary that writes it
// says what null means there). Strings are escaped (quote, backslash, control characters as
// \uXXXX); they are taken as UTF-8 and passed through otherwise.
//
//   JsonWriter w;
//   w.beginObject().key("frames").value(51).key("peak").beginObject()
//    .key("value").value(2.5).endObject().endObject();
//   w.str();  // {"frames": 51, "peak": {"value": 2.5}} with line breaks
// Misuse (a value where a key is due, endObject inside an array, str() before every object
// and array is closed) throws std::logic_error.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace somato {

/// `s` as a JSON string literal, quotes included.
std::string jsonString(std::string_view s);

class JsonWriter {
 public:
  JsonWriter& beginObject();
  JsonWriter& endObject();
  JsonWriter& beginArray();
  JsonWriter& endArray();
  /// The next member's name (inside an object only).
  JsonWriter& key(std::string_view name);
  JsonWriter& value(double v);  ///< null if not finite
  JsonWriter& value(int v);
  JsonWriter& value(bool v);
  JsonWriter& value(std::string_view v);
  JsonWriter& value(const char* v) { return value(std::string_view(v)); }
  JsonWriter& null();
  /// The document; every object and array must be closed.
  const std::string& str() const;

 private:
  void beforeValue();
  void newline();
  std::string out_;
  struct Level {
    bool object = false;
    bool empty = true;
    bool key_done = false;
  };
  std::vector<Level> stack_;
  bool done_ = false;
};

}  // namespace somato

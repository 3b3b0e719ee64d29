// The JSON writer (json.h).
#include <somato/core/io/json.h>
#include <somato/core/io/text.h>

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace somato {

std::string jsonString(std::string_view s) {
  std::string out = "\"";
  for (const char ch : s) {
    const unsigned char c = static_cast<unsigned char>(ch);
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\r':
        out += "\\r";
        break;
      default:
        if (c < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += ch;
        }
    }
  }
  return out + "\"";
}

void JsonWriter::newline() {
  out_ += '\n';
  out_.append(2 * stack_.size(), ' ');
}

void JsonWriter::beforeValue() {
  if (done_) throw std::logic_error("JsonWriter: a value after the document's end");
  if (stack_.empty()) return;
  Level& l = stack_.back();
  if (l.object) {
    if (!l.key_done) throw std::logic_error("JsonWriter: a value in an object needs a key");
    l.key_done = false;
    return;
  }
  if (!l.empty) out_ += ',';
  l.empty = false;
  newline();
}

JsonWriter& JsonWriter::key(std::string_view name) {
  if (stack_.empty() || !stack_.back().object || stack_.back().key_done)
    throw std::logic_error("JsonWriter: a key outside an object or twice");
  Level& l = stack_.back();
  if (!l.empty) out_ += ',';
  l.empty = false;
  l.key_done = true;
  newline();
  out_ += jsonString(name);
  out_ += ": ";
  return *this;
}

JsonWriter& JsonWriter::beginObject() {
  beforeValue();
  out_ += '{';
  stack_.push_back({true, true, false});
  return *this;
}

JsonWriter& JsonWriter::beginArray() {
  beforeValue();
  out_ += '[';
  stack_.push_back({false, true, false});
  return *this;
}

JsonWriter& JsonWriter::endObject() {
  if (stack_.empty() || !stack_.back().object || stack_.back().key_done)
    throw std::logic_error("JsonWriter: endObject without an open object (or after a key)");
  const bool empty = stack_.back().empty;
  stack_.pop_back();
  if (!empty) newline();
  out_ += '}';
  done_ = stack_.empty();
  return *this;
}

JsonWriter& JsonWriter::endArray() {
  if (stack_.empty() || stack_.back().object)
    throw std::logic_error("JsonWriter: endArray without an open array");
  const bool empty = stack_.back().empty;
  stack_.pop_back();
  if (!empty) newline();
  out_ += ']';
  done_ = stack_.empty();
  return *this;
}

JsonWriter& JsonWriter::value(double v) {
  beforeValue();
  out_ += std::isfinite(v) ? text::roundTripNumber(v) : "null";
  done_ = stack_.empty();
  return *this;
}

JsonWriter& JsonWriter::value(int v) {
  beforeValue();
  out_ += std::to_string(v);
  done_ = stack_.empty();
  return *this;
}

JsonWriter& JsonWriter::value(bool v) {
  beforeValue();
  out_ += v ? "true" : "false";
  done_ = stack_.empty();
  return *this;
}

JsonWriter& JsonWriter::value(std::string_view v) {
  beforeValue();
  out_ += jsonString(v);
  done_ = stack_.empty();
  return *this;
}

JsonWriter& JsonWriter::null() {
  beforeValue();
  out_ += "null";
  done_ = stack_.empty();
  return *this;
}

const std::string& JsonWriter::str() const {
  if (!stack_.empty()) throw std::logic_error("JsonWriter: unclosed object or array");
  return out_;
}

}  // namespace somato

// Tests of core/io/json.h: documents that a strict reader parses back to the values written,
// escapes, non-finite numbers as null, misuse refused.
#include <somato/core/io/json.h>

#include <gtest/gtest.h>

#include "json_reader.h"

#include <cmath>
#include <limits>

namespace somato {
namespace json_test {

TEST(Json, WrittenDocumentParsesBackToItsValues) {
  JsonWriter w;
  w.beginObject()
      .key("name")
      .value("knee \"r\"\\\n\x01")
      .key("frames")
      .value(51)
      .key("ok")
      .value(true)
      .key("tiny")
      .value(1e-300)
      .key("third")
      .value(1.0 / 3)
      .key("nan")
      .value(std::numeric_limits<double>::quiet_NaN())
      .key("inf")
      .value(-std::numeric_limits<double>::infinity())
      .key("list")
      .beginArray()
      .value(1.5)
      .null()
      .beginObject()
      .endObject()
      .beginArray()
      .endArray()
      .endArray()
      .key("empty")
      .beginObject()
      .endObject()
      .endObject();
  const test::JsonValue v = test::parseJson(w.str());
  EXPECT_EQ(v.at("name").string, "knee \"r\"\\\n\x01");
  EXPECT_EQ(v.at("frames").number, 51);
  EXPECT_TRUE(v.at("ok").boolean);
  EXPECT_EQ(v.at("tiny").number, 1e-300);
  EXPECT_EQ(v.at("third").number, 1.0 / 3);  // round trip
  EXPECT_EQ(v.at("nan").type, test::JsonValue::Type::Null);
  EXPECT_EQ(v.at("inf").type, test::JsonValue::Type::Null);
  ASSERT_EQ(v.at("list").array.size(), 4u);
  EXPECT_EQ(v.at("list").array[0].number, 1.5);
  EXPECT_EQ(v.at("list").array[1].type, test::JsonValue::Type::Null);
  EXPECT_EQ(v.at("list").array[2].type, test::JsonValue::Type::Object);
  EXPECT_EQ(v.at("list").array[3].type, test::JsonValue::Type::Array);
  EXPECT_TRUE(v.at("empty").object.empty());
  EXPECT_EQ(jsonString("a\tb"), "\"a\\tb\"");
}

TEST(Json, MisuseIsRefused) {
  JsonWriter a;
  a.beginObject();
  EXPECT_THROW(a.value(1), std::logic_error);  // a value without a key
  EXPECT_THROW(a.str(), std::logic_error);     // unclosed
  EXPECT_THROW(a.endArray(), std::logic_error);
  JsonWriter b;
  b.beginArray();
  EXPECT_THROW(b.key("x"), std::logic_error);
  EXPECT_THROW(b.endObject(), std::logic_error);
  b.endArray();
  EXPECT_THROW(b.value(2), std::logic_error);                        // after the document
  EXPECT_THROW(test::parseJson("{\"a\": 1,}"), std::runtime_error);  // the reader is strict
  EXPECT_THROW(test::parseJson("{\"a\": NaN}"), std::runtime_error);
}

}  // namespace json_test
}  // namespace somato

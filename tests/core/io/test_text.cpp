// Tests of core/src/io/text.cpp: trimming, case, splitting, number formats.
#include <somato/core/io/text.h>

#include <gtest/gtest.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <sstream>

namespace somato::text {
namespace text_test {

using Strings = std::vector<std::string>;

TEST(Text, TrimRemovesEveryKindOfWhitespace) {
  EXPECT_EQ(trim(" \t\r\n\v\fa b\f\v\n\r\t "), "a b");
  EXPECT_EQ(trim("a"), "a");
  EXPECT_EQ(trim(""), "");
  EXPECT_EQ(trim(" \t\r\n"), "");
  // Only the given characters: XML space keeps a form feed, C3D padding strips NULs.
  EXPECT_EQ(trim("\f a \n", " \t\r\n"), "\f a");
  const std::string padded("\0 LABEL\t\0\0", 10);
  EXPECT_EQ(trim(padded, std::string_view(" \0\t", 3)), "LABEL");
}

TEST(Text, LowerAndUpperAreAscii) {
  EXPECT_EQ(lower("Time X_1 \xC3\x89"), "time x_1 \xC3\x89");
  EXPECT_EQ(upper("point:Labels \xC3\xA9"), "POINT:LABELS \xC3\xA9");
}

TEST(Text, SplitKeepsEmptyFields) {
  EXPECT_EQ(split("a,b,c", ','), (Strings{"a", "b", "c"}));
  EXPECT_EQ(split("a,,b", ','), (Strings{"a", "", "b"}));
  EXPECT_EQ(split("a,", ','), (Strings{"a", ""}));
  EXPECT_EQ(split(",a", ','), (Strings{"", "a"}));
  EXPECT_EQ(split("", ','), (Strings{""}));
  EXPECT_EQ(split("0:2.5:26", ':'), (Strings{"0", "2.5", "26"}));
}

TEST(Text, SplitNonEmptyDropsEmptyFields) {
  EXPECT_EQ(splitNonEmpty("a,,b,", ','), (Strings{"a", "b"}));
  EXPECT_EQ(splitNonEmpty(",", ','), Strings{});
  EXPECT_EQ(splitNonEmpty("", ','), Strings{});
  EXPECT_EQ(splitNonEmpty("pelvis", ','), Strings{"pelvis"});
}

TEST(Text, SplitWhitespaceMatchesStreamExtraction) {
  for (const std::string line : {"  a \t b\r\n", "", " \v\f ", "time\tx y", "1 2  3"}) {
    std::istringstream in(line);
    Strings expected, got;
    std::string f;
    while (in >> f) expected.push_back(f);
    for (std::string_view v : splitWhitespace(line)) got.emplace_back(v);
    EXPECT_EQ(got, expected) << line;
  }
  const auto xml = splitWhitespace("1\f2 3", " \t\n\r");
  ASSERT_EQ(xml.size(), 2u);
  EXPECT_EQ(xml[0], "1\f2");
}

std::vector<double> sampleNumbers() {
  std::vector<double> v = {0.0,
                           -0.0,
                           0.1,
                           -1.0,
                           1e-9,
                           1e14,
                           1e15,
                           1e16,
                           123.5,
                           1.0 / 3,
                           M_PI,
                           2e-308,
                           5e-324,
                           1e308,
                           -7.25e-5,
                           std::numeric_limits<double>::max(),
                           std::numeric_limits<double>::infinity(),
                           -std::numeric_limits<double>::infinity()};
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> e(-30, 30), m(-1, 1);
  for (int i = 0; i < 200; ++i) v.push_back(m(rng) * std::pow(10.0, e(rng)));
  return v;
}

double readBack(const std::string& s) { return std::strtod(s.c_str(), nullptr); }

TEST(Text, SignificantNumberIsPrintfG) {
  char buf[64];
  for (double v : sampleNumbers())
    for (int digits : {3, 6, 9, 10, 17}) {
      std::snprintf(buf, sizeof buf, "%.*g", digits, v);
      EXPECT_EQ(significantNumber(v, digits), buf) << v;
      std::ostringstream os;
      os.precision(digits);
      os << v;
      EXPECT_EQ(significantNumber(v, digits), os.str()) << v;
    }
  EXPECT_EQ(exactNumber(0.1), "0.10000000000000001");
  std::string out = "x=";
  appendSignificant(out, 2.5, 17);
  EXPECT_EQ(out, "x=2.5");
}

TEST(Text, NumbersReadBack) {
  for (double v : sampleNumbers()) {
    EXPECT_EQ(readBack(exactNumber(v)), v);
    EXPECT_EQ(readBack(shortestNumber(v)), v);
    EXPECT_EQ(readBack(roundTripNumber(v)), v);
    EXPECT_LE(shortestNumber(v).size(), exactNumber(v).size());
  }
  EXPECT_EQ(shortestNumber(0.1), "0.1");
  EXPECT_EQ(shortestNumber(-1), "-1");
  EXPECT_EQ(shortestNumber(1e-9), "1e-09");
  EXPECT_EQ(roundTripNumber(0.1), "0.1");
  EXPECT_EQ(roundTripNumber(1e14), "100000000000000");
  EXPECT_EQ(roundTripNumber(1.0 / 3), "0.3333333333333333");
  EXPECT_EQ(roundTripNumber(0.1 + 0.2), "0.30000000000000004");
  EXPECT_EQ(significantNumber(std::nan(""), 9), "nan");
}

TEST(Text, RoundTripNumberIsTheFirstOf15To17DigitsThatReadsBack) {
  char buf[64];
  for (double v : sampleNumbers()) {
    for (int digits = 15; digits <= 17; ++digits) {
      std::snprintf(buf, sizeof buf, "%.*g", digits, v);
      if (std::strtod(buf, nullptr) == v) break;
    }
    EXPECT_EQ(roundTripNumber(v), buf) << v;
  }
}

TEST(Text, XmlEscapeWritesEntitiesAndDropsControlCharacters) {
  EXPECT_EQ(xmlEscape("a<b>&\"c'd"), "a&lt;b&gt;&amp;&quot;c&apos;d");
  EXPECT_EQ(xmlEscape(std::string("x\ty\x01z\n", 7)), "x\tyz");
  EXPECT_EQ(xmlEscape("m\xc3\xbcscle"), "m\xc3\xbcscle");  // UTF-8 bytes kept
  EXPECT_EQ(xmlEscape(""), "");
}

}  // namespace text_test
}  // namespace somato::text

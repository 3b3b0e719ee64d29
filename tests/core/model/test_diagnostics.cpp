// Tests of core/src/model/diagnostics.cpp: the one-line form of a problem and InputError.
#include <somato/core/model/diagnostics.h>

#include "test_support.h"

namespace somato {
namespace diagnostics_test {

TEST(Diagnostics, FullForm) {
  const Diagnostic d{"arm.xml", 12, "wire", "biceps_long", "unknown body 'humerous'"};
  EXPECT_EQ(d.str(), "arm.xml:12: element 'wire' name='biceps_long': unknown body 'humerous'");
}

TEST(Diagnostics, MissingPartsAreLeftOut) {
  EXPECT_EQ((Diagnostic{"a.sto", 0, "", "", "cannot open"}).str(), "a.sto: cannot open");
  EXPECT_EQ((Diagnostic{"", 7, "body", "", "mass must be > 0"}).str(),
            "line 7: element 'body': mass must be > 0");
  EXPECT_EQ((Diagnostic{"", 0, "", "ulna", "has no joint"}).str(), "name='ulna': has no joint");
}

TEST(Diagnostics, InputErrorListsEveryProblem) {
  const InputError e({{"m.xml", 3, "body", "a", "first"}, {"m.xml", 9, "joint", "j", "second"}});
  EXPECT_EQ(std::string(e.what()),
            "m.xml:3: element 'body' name='a': first\nm.xml:9: element 'joint' name='j': second");
  ASSERT_EQ(e.problems().size(), 2u);
  EXPECT_EQ(e.problems()[1].line, 9);
  EXPECT_STREQ(InputError({}).what(), "invalid input");
}

}  // namespace diagnostics_test
}  // namespace somato
